"""An output folder owned by one run at a time, and left with results only after a clean exit."""
import os

import pytest

from tools.analysis import outdir


def test_release_removes_the_lock_file(tmp_path):
    with outdir.claim(tmp_path / "o"):
        assert (tmp_path / "o" / outdir.LOCK_NAME).read_text().strip() == str(os.getpid())
    assert not (tmp_path / "o" / outdir.LOCK_NAME).exists()


def test_a_second_claim_is_refused_while_the_first_holds(tmp_path):
    with outdir.claim(tmp_path / "o"):
        with pytest.raises(ValueError, match=f"in use by another run \\(pid {os.getpid()}\\)"):
            outdir.claim(tmp_path / "o")
    with outdir.claim(tmp_path / "o"):          # free again
        pass


def test_a_claimer_holding_a_removed_lock_file_takes_the_new_one(tmp_path, monkeypatch):
    """The race of removal on release: the file this claimer opened is gone from the folder by the
    time it holds the lock, so it must not own the folder through it."""
    folder = tmp_path / "o"
    folder.mkdir()
    real_flock = outdir.fcntl.flock
    calls = []

    def flock_after_removal(fd, op):
        real_flock(fd, op)
        if not calls:                            # the first owner released meanwhile: file unlinked
            calls.append(fd)
            os.unlink(folder / outdir.LOCK_NAME)

    monkeypatch.setattr(outdir.fcntl, "flock", flock_after_removal)
    held = outdir.claim(folder)
    try:
        assert len(calls) == 1
        assert os.stat(folder / outdir.LOCK_NAME).st_ino == os.fstat(held._fd).st_ino
    finally:
        held.release()
