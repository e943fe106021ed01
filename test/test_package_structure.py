"""The package's shape (CONTRIBUTING.md): no import cycles between modules, rclpy only in the
nodes, and nothing in the repository that points outside it."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("search_planner", "msg_adapters")
ROS_ONLY = "search_planner.nodes"


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _runtime_imports(tree: ast.AST, name: str, is_package: bool) -> set[str]:
    """Every module a module imports at run time (function-level imports included, blocks under
    ``if TYPE_CHECKING`` excluded), resolved to absolute names."""
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                for orelse in child.orelse:
                    visit(orelse)
                continue
            if isinstance(child, ast.Import):
                found.update(alias.name for alias in child.names)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = name.split(".") if is_package else name.split(".")[:-1]
                    base = base[: len(base) - (child.level - 1)]
                    module = ".".join(base + ([child.module] if child.module else []))
                else:
                    module = child.module or ""
                found.add(module)
                found.update(f"{module}.{alias.name}" for alias in child.names)
            visit(child)

    visit(tree)
    return found


def import_graph() -> dict[str, set[str]]:
    files = [p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")]
    names = {module_name(p): p for p in files}
    graph: dict[str, set[str]] = {}
    for name, path in names.items():
        imports = _runtime_imports(ast.parse(path.read_text()), name, path.name == "__init__.py")
        # Python initialises a module's parent packages before the module, so an edge to one's
        # own ancestor package is no cycle; every other edge, function-level imports included, is.
        graph[name] = {i for i in imports if i in names and i != name and not name.startswith(i + ".")}
        graph[name] |= {i for i in imports if i.split(".")[0] in {"rclpy"}}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle among the package's modules, or None (depth-first search with colours)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt not in graph:
                continue
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (cycle := dfs(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := dfs(node)):
            return cycle
    return None


def test_cycle_finder_finds_a_planted_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_runtime_imports_resolve_relative_and_skip_type_checking():
    tree = ast.parse("from typing import TYPE_CHECKING\nfrom .x import y\nif TYPE_CHECKING:\n    import z\n"
                     "def f():\n    import w\n")
    found = _runtime_imports(tree, "pkg.sub.mod", is_package=False)
    assert {"pkg.sub.x", "pkg.sub.x.y", "w"} <= found
    assert "z" not in found


def test_no_import_cycles():
    assert find_cycle(import_graph()) is None


def test_rclpy_is_imported_only_by_the_nodes():
    graph = import_graph()
    outside = sorted(name for name, deps in graph.items()
                     if any(d.startswith("rclpy") for d in deps) and not name.startswith(ROS_ONLY))
    assert outside == []


def test_the_core_imports_without_ros():
    """Everything but the nodes and msg_adapters imports in an interpreter where rclpy and the
    message packages cannot be imported."""
    core = sorted(n for n in import_graph() if n.startswith("search_planner") and not n.startswith(ROS_ONLY)
                  and not n.endswith("__main__"))
    blocker = ("import sys\nclass Block:\n    def find_spec(self, name, path=None, target=None):\n"
               "        if name.split('.')[0] in {'rclpy', 'std_msgs', 'geometry_msgs', 'nav_msgs', 'std_srvs',"
               " 'diagnostic_msgs', 'builtin_interfaces', 'rcl_interfaces', 'lifecycle_msgs', 'visualization_msgs'}:\n"
               "            raise ImportError('blocked: ' + name)\nsys.meta_path.insert(0, Block())\n")
    code = blocker + "import importlib\n" + "".join(f"importlib.import_module({n!r})\n" for n in core)
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("pattern", [r"\.\./shared", r"SPEC ?§", r"SPEC\.md"])
def test_nothing_points_outside_the_repository(pattern):
    done = subprocess.run(["git", "grep", "-n", "-E", pattern, "--", ".", ":!*.png"], cwd=ROOT,
                          capture_output=True, text=True)
    assert done.stdout == "", done.stdout


def test_public_names_are_re_exported():
    import search_planner
    from search_planner.evaluation.monte_carlo import Evaluation
    from search_planner.model.scenario import load_scenario
    from search_planner.planning.planner import Planner

    assert search_planner.Planner is Planner
    assert search_planner.load_scenario is load_scenario
    assert search_planner.Evaluation is Evaluation
    assert sorted(search_planner.__all__) == search_planner.__all__
    for name in search_planner.__all__:
        assert getattr(search_planner, name) is not None
    with pytest.raises(AttributeError):
        search_planner.no_such_name  # noqa: B018


# a docs citation in code: docs/PAGE.md "Section name" (a comma may come between) or docs/PAGE.md §Section
CITATION = re.compile(r'docs/([a-z-]+\.md),?\s*(?:"([^"]+)"|§\s?([A-Za-z][\w-]*))')


def _titles(page: Path) -> list[str]:
    """The section headings and bold paragraph titles of a docs page, lower case, without backticks."""
    text = page.read_text()
    titles = [line.lstrip("#").strip() for line in text.splitlines() if line.startswith("#")]
    titles += re.findall(r"\*\*([^*]+)\*\*", text)
    return [t.replace("`", "").strip(" .:").lower() for t in titles]


def docs_citations() -> list[tuple[str, str, str]]:
    """(where, page, section) of every section citation in the code, tests and benchmarks."""
    found = []
    for folder in (*PACKAGES, "test", "benchmarks", "launch"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for n, line in enumerate(path.read_text().splitlines(), start=1):
                for page, quoted, word in CITATION.findall(line):
                    found.append((f"{path.relative_to(ROOT)}:{n}", page, quoted or word))
    return found


def test_cited_docs_sections_exist():
    """Code comments cite docs/ sections by name: every cited page exists and has a heading or a bold
    paragraph title containing the cited name."""
    citations = docs_citations()
    assert len(citations) > 50  # the finder finds the citations
    missing = []
    for where, page, section in citations:
        path = ROOT / "docs" / page
        name = section.replace("`", "").strip(" .:").lower()
        if not path.exists() or not any(name in title for title in _titles(path)):
            missing.append(f"{where}: docs/{page} {section!r}")
    assert missing == []


def test_no_bare_section_numbers():
    """Sections are cited by name (docs/PAGE.md "Name"); a bare section number points nowhere."""
    done = subprocess.run(["git", "grep", "-n", "-E", "§ ?[0-9]", "--", ".", ":!*.png", ":!*.tex"], cwd=ROOT,
                          capture_output=True, text=True)
    assert done.stdout == "", done.stdout


# The equation labels of the paper (H. Yetkin, C. Lutz, D. J. Stilwell, "Environmental Information
# Improves Robotic Search Performance"), as its LaTeX source defines them with \label{eq:...}.
PAPER_EQUATIONS = frozenset({
    "approximate_optimalpath", "bayesEstimator", "bayesEstimatorForLoss", "bayesEstimatorForLossCompound",
    "bestPath_searchonly", "bestPath_searchonlyAfterY", "bestPath_searchonlyCompound", "budgetConstraint_eta",
    "characterizationpath_entropy", "condExpLoss", "convolution", "cumulativeIsSum", "EEAgZY", "ellDef",
    "estimateAccuracyEstimate", "estimationaccuracy", "estimationaccuracy_wj", "estimationaccuracy_z_wj",
    "expectedLoss", "expectedLossCompound", "expectedutility", "expUtilPathCompound", "falseAlarm",
    "gain_line_cell", "gain_path_cell", "hoelfding_characterizationgain", "hoelfding_Pbar", "indicator",
    "likelihood_search", "lossFunction", "lossFunctionCompound", "optimalEhat", "pathGain", "pathGain_approximate",
    "pathGain_arranged", "pathGain_arranged2", "pathutility", "Pbar", "Pbar_line", "PzyJoint",
    "sensormodel_environment", "U2(y)", "updated_environment", "updated_search", "utility_function", "V_EEA",
    "W_EA",
})
EQUATION = re.compile(r"(?:\beq:([A-Za-z][\w()]*))|(?:\beqs?\.?\s+``?([A-Za-z][\w()]*)``?)")


def test_cited_equation_labels_are_the_papers():
    """Docs and code cite the paper's equations by label ("eq" and a colon, or "eq." and the label in
    backticks): every label cited exists in the paper."""
    files = subprocess.run(["git", "ls-files", "docs", *PACKAGES, "test", "benchmarks", "README.md", "CONTRIBUTING.md"],
                           cwd=ROOT, capture_output=True, text=True).stdout.split()
    cited, unknown = 0, []
    for name in (f for f in files if f.endswith((".py", ".md"))):
        for n, line in enumerate((ROOT / name).read_text().splitlines(), start=1):
            for colon, dotted in EQUATION.findall(line):
                label = colon or dotted
                label = label[:-1] if label.endswith(")") and "(" not in label else label
                cited += 1
                if label not in PAPER_EQUATIONS:
                    unknown.append(f"{name}:{n}: {label}")
    assert cited > 20 and unknown == []
