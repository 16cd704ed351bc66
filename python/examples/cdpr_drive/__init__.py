"""A drive for the cdpr-guard daemon written from `docs/ipc.md` alone.

Only iceoryx2's Python package (0.10.0), numpy and the standard library are used: this
package does not import the `cdpr_guard` wheel. Modules:

- `wire`: the three frames (ctypes, 8-byte aligned, no padding), CRC sealing / checking and
  the robot config hash computed from the TOML file (canonical form of `docs/ipc.md`);
- `services`: the iceoryx2 node and the five services with the contract's settings;
- `plant`: a point-mass platform on rigid cables with winches (thesis 2.10) and the drive's
  own holding controller;
- `drive`: the drive loop (`python -m cdpr_drive.drive --help`, or `examples/drive.py`);
- `observe`: a status / command observer that writes what the guard published (JSON).
"""
