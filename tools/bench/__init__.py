"""The benchmarks, as JSON: rc-bench (codecs, transport, fusion, live laserrgbd, ...) and rc-sim-bench (lockstep)."""
