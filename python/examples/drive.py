"""A cdpr-guard drive in Python, written from `docs/ipc.md` alone (iceoryx2 0.10.0 + numpy).

    pip install iceoryx2==0.10.0 numpy
    cdpr-guard run --robot configs/robots/stadium_camera.toml --arm &
    python python/examples/drive.py --robot configs/robots/stadium_camera.toml --duration 5

Holds the robot at its home pose (or flies `--move-by dx,dy,dz` from it) on a simulated
point-mass plant, publishing `EncoderSample` frames and taking the guard's commands per the
contract. The code is the package `cdpr_drive` beside this file; `--help` lists the options.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from cdpr_drive.drive import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main())
