"""``python -m gripper_twin.cli``: the same as ``gripper-twin``."""
import sys

from . import main

sys.exit(main())
