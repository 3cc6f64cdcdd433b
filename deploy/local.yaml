# The main job on one machine (`bash deploy/main`). The launcher runs a Zenoh router on
# loopback; every component's .conf connects to it (scouting off: deterministic anywhere).
router: tcp/127.0.0.1:7447
status_every_s: 5
components:
  - command: laser-replay
    conf: conf/laser-replay.conf
