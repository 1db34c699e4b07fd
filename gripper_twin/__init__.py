"""gripper-twin: digital twin of a NiTi / magnetoactive-elastomer bi-layer soft gripper."""
__version__ = "0.1.0"

# `import gripper_twin` registers GripperTwin/Grasp-v0 and GripperTwin/GraspSwitch-v0 with gymnasium (a
# dependency; gymnasium and numpy only: mujoco and rerun are imported when an environment or a recording is made).
# If gymnasium is not imported yet, the registration waits for its import (a hook on the import system), so that
# processes that never use gymnasium (an FE run: 0.3–0.7 s) do not import it. It registers no CLI command: the
# command layer (gripper_twin.cli) is imported only by the console script.
import sys as _sys


def _register() -> None:
    from .env import register_envs

    register_envs()


class _RegisterAfterGymnasium:
    """Meta-path finder: lets the normal finders locate ``gymnasium`` and registers the ids once its module has
    run; it removes itself at that first import."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        _sys.meta_path.remove(self)
        from importlib.util import find_spec

        spec = find_spec(name)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        run = spec.loader.exec_module

        def exec_module(module):
            run(module)
            _register()

        spec.loader.exec_module = exec_module
        return spec


if "gymnasium" in _sys.modules:
    _register()
elif not any(isinstance(f, _RegisterAfterGymnasium) for f in _sys.meta_path):
    _sys.meta_path.insert(0, _RegisterAfterGymnasium())
