"""Benchmarks of the FE solver: :mod:`.accuracy` (error vs time, presets), :mod:`.scaling` (time vs dofs) and
:mod:`.hardcases` (the hard-case matrix). Their command line is ``gripper-twin bench ...``
(:mod:`gripper_twin.cli.bench`).

These are benchmarks, not tests: the full runs take tens of minutes and their timings depend on the machine.
``bench accuracy --quick`` is small enough for the test suite.
"""
