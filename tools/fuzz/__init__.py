"""The targets of `adcs fuzz` (tools/commands/fuzz_cmd.py), each a function ``target(h, rng, n)``.

Modules, one group of targets each: ``frames`` (codecs, receiver, hosts), ``hub`` (hub_parser,
hub_stream), ``files`` (bus_log, scenario, fault_campaign, mc_campaign, runs_csv, key_files),
``mavlink`` (mavlink); ``harness`` (the state they share and the crash book), ``mutate`` (text
mutation).
"""
