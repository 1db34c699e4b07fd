"""The package's import graph: the command layer on top, no library module reaching up, no cycle across stages.

Built from the source (``ast``): every ``import`` and ``from ... import`` of every module, at module level or
inside a function, relative imports resolved. A module's stage is its first component under ``gripper_twin``
(``fe``, ``sim``, ``cli``, …; a top-level module such as ``errors`` or ``paper`` is its own stage).
"""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import gripper_twin

PKG = Path(gripper_twin.__file__).resolve().parent
ROOT = "gripper_twin"


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def resolve(name: str, is_package: bool, node: ast.ImportFrom) -> str:
    """Absolute module of a ``from`` import (relative levels resolved against the importing module)."""
    if node.level == 0:
        return node.module or ""
    base = name.split(".") if is_package else name.split(".")[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """Modules of the package imported anywhere in ``path`` (a ``from X import y`` counts X, and X.y if that is a
    module)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            mod = resolve(name, path.name == "__init__.py", node)
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            # the deepest module of the package that the target names
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t.startswith(ROOT) and t != name:
                out.add(t)
    return out


def graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    return {m: imports_of(m, p, known) for m, p in mods.items()}


def stage(mod: str) -> str:
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else ""


def strongly_connected(g: dict[str, set[str]]) -> list[set[str]]:
    """Tarjan's algorithm (iterative): the strongly connected components with more than one module."""
    index, low, on, stack, comps, counter = {}, {}, set(), [], [], [0]
    for root in g:
        if root in index:
            continue
        work = [(root, iter(sorted(g[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(g.get(w, ())))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = set()
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.add(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        comps.append(comp)
    return comps


def test_graph_sees_relative_and_function_level_imports():
    # sanity of the parser on known edges: a relative import at module level, one inside a function
    g = graph()
    assert "gripper_twin.errors" in g["gripper_twin.fe.params"]
    assert "gripper_twin.fe.grip" in g["gripper_twin.cli.fe"]          # imported inside run_grip_force
    assert "gripper_twin.cli.common" in g["gripper_twin.cli.fe"]
    assert len(g) > 60


def test_tarjan_finds_a_planted_cycle():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert strongly_connected(g) == [{"a", "b", "c"}]


def test_no_library_module_imports_the_command_layer():
    up = sorted(f"{m} -> {t}" for m, ts in graph().items() if stage(m) != "cli" and m != ROOT + ".__main__"
                for t in ts if stage(t) == "cli")
    assert not up, "library modules importing the command layer:\n" + "\n".join(up)


def test_no_import_cycle_across_stages():
    bad = [sorted(c) for c in strongly_connected(graph()) if len({stage(m) for m in c}) > 1]
    assert not bad, f"import cycles across stages: {bad}"


def test_no_import_cycle_through_the_command_layer():
    g = graph()
    cli_cycles = [sorted(c) for c in strongly_connected(g) if any(stage(m) == "cli" for m in c)]
    assert not cli_cycles, cli_cycles


def test_importing_a_stage_registers_no_command():
    # at run time: importing every library stage loads nothing of the command layer
    stages = sorted({stage(m) for m in modules()} - {"", "cli", "__main__"})
    code = ("import sys\n" + "".join(f"import gripper_twin.{s}\n" for s in stages)
            + "print(sorted(m for m in sys.modules if m.startswith('gripper_twin.cli')))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       cwd=PKG.parent)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]", p.stdout


# known module edges that close a cycle between stages (not between modules); each is a move waiting to be
# made (none left: the scene-recording benchmark moved from replay/bench.py to scenes/bench.py)
KNOWN_STAGE_CYCLE_EDGES: set[tuple[str, str]] = set()


def test_stages_form_a_pipeline_without_cycles():
    # stage level: fe -> surrogate -> sim -> scenes -> env etc. never loops back (the root package, which
    # imports env to register the gymnasium ids and is imported for __version__, is left out)
    g = graph()
    assert KNOWN_STAGE_CYCLE_EDGES <= {(m, t) for m, ts in g.items() for t in ts}, "a known edge is gone: drop it"
    S: dict[str, set[str]] = {}
    for m, ts in g.items():
        for t in ts:
            a, b = stage(m), stage(t)
            if a and b and a != b and a != "__main__" and (m, t) not in KNOWN_STAGE_CYCLE_EDGES:
                S.setdefault(a, set()).add(b)
    cycles = strongly_connected({k: S.get(k, set()) for k in set(S) | {b for v in S.values() for b in v}})
    assert not cycles, f"stage-level import cycles: {cycles}"
    assert "cli" not in {b for a, v in S.items() if a != "cli" for b in v}
