"""Subcommands registered with :func:`gripper_twin.cli.register` (imported lazily by the CLI)."""
