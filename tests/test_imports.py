"""The package's structure: no import cycles, and light modules that stay light."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "fosmc"


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _import_time_edges() -> dict[str, set[str]]:
    """fosmc module -> the fosmc modules it imports when it is imported (statements at module
    level, including those inside if/try blocks; imports inside functions are deferred and
    cannot form an import-time cycle)."""
    modules = {_module_name(p): p for p in SRC.rglob("*.py")}
    edges: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        tree = ast.parse(path.read_text())
        pending = list(tree.body)
        while pending:
            node = pending.pop()
            if isinstance(node, (ast.If, ast.Try)):
                pending += node.body + node.orelse + getattr(node, "finalbody", []) + \
                    [h for handler in getattr(node, "handlers", []) for h in handler.body]
                continue
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    base = ".".join(anchor + ([node.module] if node.module else []))
                targets = [base] + [f"{base}.{a.name}" for a in node.names]
            else:
                continue
            edges[name] |= {t for t in targets if t in modules and t != name}
    return edges


def test_no_import_cycles():
    edges = _import_time_edges()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for nxt in sorted(edges[m]):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)
    assert len(edges) > 40  # every module was seen


HEAVY = ("numba", "scipy", "matplotlib", "pandas", "pyarrow", "optuna", "pinocchio", "mujoco", "distributed")
RUNNING = ("fosmc.build", "fosmc.simulate", "fosmc.engines", "fosmc.sweep", "fosmc.batch", "fosmc.many",
           "fosmc.plants", "fosmc.models", "fosmc.realtime", "fosmc.experiments")


def _loaded_after(statement: str) -> list[str]:
    code = f"import sys, json; {statement}; print(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_reading_a_config_imports_nothing_that_builds_or_runs():
    loaded = _loaded_after("import fosmc.config; fosmc.config.load_config('paper', {'controller.kind': 'aftfosmc'})")
    assert not [m for m in loaded if m.split(".")[0] in HEAVY]
    assert not [m for m in loaded if m.startswith(RUNNING)]


def test_the_public_face_is_lazy():
    loaded = _loaded_after("import fosmc; fosmc.ConfigError, fosmc.__version__")
    assert not [m for m in loaded if m.split(".")[0] in HEAVY or m.startswith("fosmc.config")]
    import fosmc

    for name in fosmc.__all__:
        assert getattr(fosmc, name) is not None, name
