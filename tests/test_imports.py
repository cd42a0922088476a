"""The package's import graph has no cycles, counting imports inside functions (they only hide a cycle until run)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def module_names(top: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file of the package at ``top``."""
    names = {}
    for path in top.rglob("*.py"):
        parts = list(path.relative_to(top.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


def _type_checking_only(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> bool:
    while node in parents:
        node = parents[node]
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            return True
    return False


def import_graph(top: Path) -> dict[str, set[str]]:
    """Module -> the package's modules it imports (``from X import Y`` goes to X.Y where that is a module)."""
    modules = module_names(top)
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        tree = ast.parse(path.read_text())
        parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(tree):
            if _type_checking_only(node, parents):
                continue
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*anchor, base] if base else anchor)
                targets = [
                    f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                    for a in node.names
                ]
            graph[name] |= {t for t in targets if t in modules and t != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle (as a path back to its start) per strongly connected group of modules."""
    found, done = [], set()
    for start in sorted(graph):
        stack, on_path = [(start, iter(sorted(graph[start])))], [start]
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                stack.pop()
                on_path.pop()
                done.add(node)
            elif child in on_path:
                loop = on_path[on_path.index(child) :] + [child]
                if not any(set(loop) <= set(c) for c in found):
                    found.append(loop)
            elif child not in done:
                stack.append((child, iter(sorted(graph[child]))))
                on_path.append(child)
    return found


def test_the_package_has_no_import_cycles():
    graph = import_graph(ROOT / "hrc_viz")
    assert len(graph) > 50 and graph["hrc_viz.supervisor.loop"]  # the graph was really built
    assert cycles(graph) == []


def test_the_check_finds_a_cycle_through_a_function_level_import(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "dmp").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "dmp" / "__init__.py").write_text("")
    (pkg / "dmp" / "cartesian.py").write_text("def f():\n    from pkg.dmp.switching import g\n")
    (pkg / "dmp" / "switching.py").write_text("from pkg.dmp.cartesian import f\n")
    (pkg / "typed.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg import other\n"
    )
    (pkg / "other.py").write_text("from . import typed\n")
    found = cycles(import_graph(pkg))
    assert found == [["pkg.dmp.cartesian", "pkg.dmp.switching", "pkg.dmp.cartesian"]]
