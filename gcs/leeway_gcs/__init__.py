"""leeway-gcs: a ground station for the leeway companion daemon, on pymavlink.

- `schema`: the daemon's NAMED_VALUE_FLOATs, STATUSTEXTs, parameters and commands (schema.json).
- `state`: PURE: the ground station's picture of the flight, fed one message at a time.
- `mapdata`: the map document `leeway policy map` writes (terrain, designated wind, displacements).
- `status`: the text of the status view (pure) and its curses loop.
- `mapview`: the live map (matplotlib).
- `link`: connecting, signing, heartbeats and the three commands.
- `tlog`: reading tlogs (replay, summary).
- `cli`: `leeway-gcs`.
- `mavproxy_module`: MAVProxy's `module load leeway`.
"""
