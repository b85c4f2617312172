"""Project layout rules: a Blender-free core, a valid extension manifest, a clean zip."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BLENDER_EXT = os.environ.get("PHOTOPOSE_BLENDER_EXT")


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_core_never_imports_blender():
    offenders = {str(p.relative_to(ROOT)): sorted(_imports(p) & {"bpy", "mathutils", "bmesh", "bpy_extras"})
                 for p in (ROOT / "core").rglob("*.py")}
    assert {k: v for k, v in offenders.items() if v} == {}


def test_core_imports_only_stdlib_and_numpy():
    allowed = set(sys.stdlib_module_names) | {"numpy", "core"}
    extra = {str(p.relative_to(ROOT)): sorted(_imports(p) - allowed) for p in (ROOT / "core").rglob("*.py")}
    assert {k: v for k, v in extra.items() if v} == {}


def test_core_uses_relative_imports_inside_the_package():
    # absolute "import core..." inside core would depend on the folder's name
    absolute = [str(p.relative_to(ROOT)) for p in (ROOT / "core").rglob("*.py") if "core" in _imports(p)]
    assert absolute == []


def test_import_core_from_repo_root_in_a_fresh_interpreter():
    out = subprocess.run([sys.executable, "-c", "import core, sys; print(sorted(core.preset_names()))"],
                         cwd=ROOT, capture_output=True, text=True, check=True)
    assert "taylor_human" in out.stdout


def test_extension_modules_expose_classes_tuples():
    for module in ("operators", "panels", "properties"):
        path = ROOT / module / "__init__.py" if (ROOT / module).is_dir() else ROOT / f"{module}.py"
        tree = ast.parse(path.read_text())
        assigned = [t.id for node in ast.walk(tree) if isinstance(node, (ast.Assign, ast.AnnAssign))
                    for t in ([node.target] if isinstance(node, ast.AnnAssign) else node.targets)
                    if isinstance(t, ast.Name)]
        assert "classes" in assigned, module


#: The benchmark and evaluation modules (``bench/``): never shipped.
BENCH_MODULES = {p.name for p in (ROOT / "bench").glob("*.py")} - {"__init__.py", "__main__.py", "cli.py"} | {
    "bench.py", "mocap_bench.py", "series_bench.py", "simulate.py", "evaluate.py", "bvh.py"}


def _extension_sources() -> list[Path]:
    """The extension's Python files: the root modules and the runtime packages."""
    files = [p for p in ROOT.glob("*.py")]
    for package in ("core", "bridge", "operators", "panels"):
        files += (ROOT / package).rglob("*.py")
    return sorted(p for p in files if "__pycache__" not in p.parts)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _import_graph(paths: list[Path]) -> dict[str, set[str]]:
    """Module -> the project modules it imports, at the top level or inside functions.

    ``from X import name`` counts as importing X, or X.name where that is a module."""
    modules = {_module_name(p): p for p in paths}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".") if package else []
                    base = base[:len(base) - (node.level - 1)]
                    stem = ".".join(base + ([node.module] if node.module else []))
                else:
                    stem = node.module or ""
                targets = [f"{stem}.{a.name}".lstrip(".") if f"{stem}.{a.name}".lstrip(".") in modules else stem
                           for a in node.names]
            edges.update(t for t in targets if t in modules and t != name)
        graph[name] = edges
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycles_between_the_extensions_modules():
    graph = _import_graph(_extension_sources())
    assert "bridge.figure" in graph and "core.solve.solver" in graph  # the graph is the project's
    assert _cycles(graph) == []


def test_no_import_cycles_in_the_benchmarks():
    bench = sorted((ROOT / "bench").glob("*.py"))
    assert _cycles(_import_graph(bench)) == []


def test_the_cycle_finder_finds_a_lazy_cycle(tmp_path):
    # a cycle through an import inside a function counts
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(graph) == [["a", "b", "c"]]


#: No shipped module much over 400 lines (#10): one topic each, readable at a sitting.
MAX_MODULE_LINES = 420


def test_no_shipped_module_is_much_over_400_lines():
    sizes = {str(p.relative_to(ROOT)): len(p.read_text(encoding="utf-8").splitlines())
             for p in _extension_sources()}
    assert len(sizes) > 50 and max(sizes.values()) > 200  # the project's own modules were read
    assert {name: n for name, n in sizes.items() if n > MAX_MODULE_LINES} == {}


def test_core_never_imports_the_benchmarks_or_the_extension():
    offenders = {str(p.relative_to(ROOT)): sorted(_imports(p) & {"bench", "bridge", "operators", "panels"})
                 for p in (ROOT / "core").rglob("*.py")}
    assert {k: v for k, v in offenders.items() if v} == {}


def _need_blender_ext() -> str:
    if not BLENDER_EXT or not Path(BLENDER_EXT).exists():
        pytest.skip("PHOTOPOSE_BLENDER_EXT not set: run the suite with tools/test.sh, which installs "
                    "bpy and points it at Blender's blender_ext.py")
    return BLENDER_EXT


def test_manifest_validates_with_blenders_extension_tool():
    tool = _need_blender_ext()
    out = subprocess.run([sys.executable, tool, "validate", str(ROOT)], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Success" in out.stdout


def test_built_zip_holds_the_extension_and_no_dev_files(tmp_path):
    tool = _need_blender_ext()
    out = subprocess.run([sys.executable, tool, "build", "--source-dir", str(ROOT), "--output-dir", str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    (zip_path,) = tmp_path.glob("photo_pose-*.zip")
    names = zipfile.ZipFile(zip_path).namelist()
    for required in ("blender_manifest.toml", "__init__.py", "operators/__init__.py", "panels/__init__.py",
                     "properties.py", "bridge/__init__.py", "bridge/rig.py",
                     "core/__init__.py", "core/solve/solver.py", "core/model/presets/taylor_human.json",
                     "core/keypoints/formats/openpose_body25.json", "core/rigging/rigmaps/rigify_metarig.json",
                     "core/rank/data/human12.npz", "core/rank/data/human12.md"):
        assert required in names
    for name in names:
        top = name.split("/")[0]
        assert top not in {"tests", "tools", ".ci", ".git", "samples", "bench", "docs"} and not top.startswith(".venv"), name
        assert "__pycache__" not in name and not name.endswith(".pyc"), name
    # no benchmark or evaluation code anywhere in the zip, whatever folder it would sit in
    runtime_only = {name for name in names if name.rsplit("/", 1)[-1] in BENCH_MODULES}
    assert runtime_only == set()
    # and everything in the zip that is Python is importable runtime code of the extension
    python = {name for name in names if name.endswith(".py")}
    assert python == {str(p.relative_to(ROOT)) for p in _extension_sources()}
