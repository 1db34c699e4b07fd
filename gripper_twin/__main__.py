"""``python -m gripper_twin``: the same as ``gripper-twin``."""
import sys

from .cli import main

sys.exit(main())
