import pytest

from flightsw.component import Arg, Channel, CommandRefused, CommandType, Component, EventType, Param


class Demo(Component):
    PARAMS = (Param("GAIN", 1.0, 0.0, 10.0, "a gain"),)
    CHANNELS = (Channel("RATE", "deg/s"),)
    EVENTS = (EventType("HELLO", "INFO", "hello {who}"),)
    COMMANDS = (CommandType("SET_X", (Arg("x", -1.0, 1.0),), "do_set", modes=("NOMINAL",)),)

    def do_set(self, x):
        self.x = x
        return f"x = {x}"


def test_parameters_are_bounded():
    d = Demo({"GAIN": 2.0})
    assert d.params["GAIN"] == 2.0
    d.set_param("GAIN", 3.0)
    for bad in (11.0, float("nan"), "3"):
        with pytest.raises(CommandRefused, match="GAIN"):
            d.set_param("GAIN", bad)
    with pytest.raises(CommandRefused, match="unknown parameter"):
        d.set_param("NOPE", 1.0)
    with pytest.raises(ValueError, match="out of range"):
        Demo({"GAIN": -1.0})


def test_commands_check_arguments_and_mode():
    d = Demo()
    assert d.command("SET_X", (0.5,), mode="NOMINAL") == "x = 0.5"
    with pytest.raises(CommandRefused, match="out of range"):
        d.command("SET_X", (2.0,), mode="NOMINAL")
    with pytest.raises(CommandRefused, match="not allowed in mode SAFE"):
        d.command("SET_X", (0.5,), mode="SAFE")
    with pytest.raises(CommandRefused, match="takes 1 argument"):
        d.command("SET_X", (), mode="NOMINAL")
    with pytest.raises(CommandRefused, match="unknown command"):
        d.command("FLY", ())


def test_events_are_formatted_logged_and_forwarded():
    seen = []
    d = Demo(on_event=seen.append)
    d.emit(1.5, "HELLO", who="ground")
    assert d.events[-1].text == "hello ground" and seen[0].severity == "INFO" and d.event_count == 1


class Typed(Component):
    CHANNELS = (Channel("Q", type="f32[4]"), Channel("N", type="i32"), Channel("OK", type="bool"),
                Channel("WHO", type="text"), Channel("X"), Channel("TWICE", type="f32", source="twice"))

    def twice(self):
        return 2 * self.tlm["X"]


def test_channels_are_read_in_their_declared_type():
    t = Typed()
    assert all(v != v for v in t.channel("Q")) and t.channel("N") == 0 and t.channel("OK") is False
    assert t.channel("WHO") == "" and t.channel("X") == 0.0 and t.channel_problems() == []
    t.tlm.update(Q=[0.0, 0.0, 0.6, 0.8], N=3, OK=True, WHO="ground", X=1.25)
    assert t.channel("Q") == [0.0, 0.0, 0.6, 0.8] and t.channel("N") == 3 and t.channel("OK") is True
    assert t.channel("WHO") == "ground" and t.channel("TWICE") == 2.5       # derived: computed when read
    assert "TWICE" not in t.tlm
    t.tlm.update(Q=[1.0, 2.0], N="three")
    assert t.channel_problems() == ["Q: [1.0, 2.0] is not f32[4]", "N: 'three' is not i32"]
    assert all(v != v for v in t.channel("Q")) and t.channel("N") == 0   # the type's "no value"
    with pytest.raises(ValueError, match="channel type 'f64'"):
        Channel("BAD", type="f64")


def test_event_listeners_hear_every_event_beside_on_event():
    seen, heard = [], []
    d = Demo(on_event=seen.append)
    d.add_event_listener(heard.append)
    d.emit(2.0, "HELLO", who="link")
    assert seen == heard and heard[0].text == "hello link"
