"""The package's shape: explicit signatures, one vocabulary, no algorithm-to-algorithm imports, no import cycles,
modules under 500 lines, and no references to design notes outside the repository."""

import ast
import inspect
import re
from pathlib import Path

import pytest

import sb3_safe
from sb3_safe.common.ppo_base import SafePPOBase
from sb3_safe.common.trust_region_algorithm import SafeTrustRegionBase

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "sb3_safe"
ALGORITHM_FOLDERS = ("ppo_lag", "cppo_pid", "ipo", "p3o", "p2bpo", "unconstrained_ppo", "cpo", "pcpo", "focops", "trpo_lag")
ALGORITHMS = [sb3_safe.PPOLag, sb3_safe.CPPOPID, sb3_safe.IPO, sb3_safe.P3O, sb3_safe.P2BPO, sb3_safe.UnconstrainedPPO]
ALGORITHMS += [sb3_safe.FOCOPS, sb3_safe.CPO, sb3_safe.PCPO, sb3_safe.TRPOLag]
#: deliberate per-algorithm defaults that differ from SafePPOBase's (OmniSafe's yaml of each algorithm)
DEFAULT_OVERRIDES = {"IPO": {"n_epochs": 10}, "P3O": {"n_epochs": 10}, "P2BPO": {"n_epochs": 10}}


@pytest.mark.parametrize("algo", ALGORITHMS, ids=lambda a: a.__name__)
def test_signatures_are_explicit_and_documented(algo):
    """Every argument is in the constructor's signature (no ``**kwargs``) and has a ``:param`` line, as in SB3."""
    own = inspect.signature(algo.__init__).parameters
    assert not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in own.values())
    assert {"cost_limit", "n_steps", "batch_size", "std_schedule"} <= set(own)
    base = SafeTrustRegionBase if issubclass(algo, SafeTrustRegionBase) else SafePPOBase  # CPO, PCPO, TRPOLag
    for name, param in inspect.signature(base.__init__).parameters.items():
        assert name in own, name
        expected = DEFAULT_OVERRIDES.get(algo.__name__, {}).get(name, param.default)
        assert own[name].default == expected or repr(own[name].default) == repr(expected), name
    documented = set(re.findall(r":param (\w+):", algo.__doc__))
    assert set(own) - {"self"} <= documented, sorted(set(own) - {"self"} - documented)


def test_one_vocabulary():
    """No algorithm-name prefixes on parameters; one name per concept across the classes."""
    names = {n for algo in ALGORITHMS for n in inspect.signature(algo.__init__).parameters}
    assert not {n for n in names if n.startswith(("p2bpo_", "p3o_", "ipo_", "lag_", "lambda_", "penalty_"))}
    for algo in (sb3_safe.PPOLag, sb3_safe.P2BPO, sb3_safe.FOCOPS, sb3_safe.TRPOLag):  # multipliers by gradient ascent
        assert {"multiplier_init", "multiplier_lr", "multiplier_optimizer", "multiplier_max"} <= set(
            inspect.signature(algo.__init__).parameters
        )
    for algo in (sb3_safe.PPOLag, sb3_safe.CPPOPID, sb3_safe.IPO):
        assert "loss_form" in inspect.signature(algo.__init__).parameters


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
    return {name for name in found if name.startswith("sb3_safe")}


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def test_no_algorithm_imports_another():
    for folder in ALGORITHM_FOLDERS:
        for path in (PACKAGE / folder).glob("*.py"):
            for name in _imports(path):
                other = name.split(".")[1] if name.count(".") >= 1 else ""
                assert other not in ALGORITHM_FOLDERS or other == folder, f"{path.name} imports {name}"


def test_no_import_cycles():
    """Module-level imports between sb3_safe modules form no cycle (a package's ``__init__`` re-exports only)."""
    graph = {}
    for name, path in MODULES.items():
        edges = set()
        for target in _imports(path):
            while target and target not in MODULES:
                target = target.rpartition(".")[0]
            if target and target != name and not name.startswith(target + "."):  # a package importing its children
                edges.add(target)
        graph[name] = edges
    state: dict[str, int] = {}

    def visit(node, stack):
        state[node] = 1
        for nxt in graph[node]:
            if state.get(nxt) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*stack, node, nxt]))
            if nxt not in state:
                visit(nxt, [*stack, node])
        state[node] = 2

    for node in graph:
        if node not in state and not node.endswith("__init__"):
            visit(node, [])


def test_modules_are_under_500_lines():
    long = {str(p.relative_to(ROOT)): n for p in PACKAGE.rglob("*.py") if (n := len(p.read_text().splitlines())) > 500}
    assert not long, long


# The forms a citation of the working notes outside the repository takes (a notes file with a section sign, the
# integration notes' name, the shared folder one level up, a numbered decision or pitfall of their index), spelled
# in pieces so that this file does not contain one itself and is checked like every other file.
_NOTES_FILES = "|".join(("algorithms", "tasks", "curricula"))
_OUTSIDE = "|".join(("sb3" + "-integration", r"\.\./" + "shared", "README" + " decision", "pitfall" + " P[0-9]"))
DESIGN_NOTES = re.compile(rf"({_NOTES_FILES})\.md *§|{_OUTSIDE}")


def test_no_references_outside_the_repository():
    """Code, tests, configs and docs cite docs/ or the papers, never design notes that users do not have."""
    offenders = []
    for folder in ("sb3_safe", "tests", "benchmarks", "docs"):
        for path in (ROOT / folder).rglob("*"):
            if path.is_file() and path.suffix in {".py", ".yml", ".md", ".rst", ".txt"}:
                for number, line in enumerate(path.read_text(errors="ignore").splitlines(), 1):
                    if DESIGN_NOTES.search(line):
                        offenders.append(f"{path.relative_to(ROOT)}:{number}")
    assert not offenders, offenders[:20]


DOCS_REF = re.compile(r"docs/([\w/.-]+\.rst)(?:, \"([^\"\n]+)\"|, '([^'\n]+)')?")


def test_docs_references_resolve():
    """Every ``docs/<page>.rst`` cited in the code names a page that exists, and a cited section exists in it."""
    missing = []
    for path in list(PACKAGE.rglob("*.py")) + list(PACKAGE.rglob("*.yml")) + list((ROOT / "tests").rglob("*.py")):
        for match in DOCS_REF.finditer(path.read_text()):
            page = ROOT / "docs" / match.group(1)
            section = match.group(2) or match.group(3)
            if not page.is_file():
                missing.append(f"{path.relative_to(ROOT)}: {match.group(0)}")
            elif section and section not in page.read_text():
                missing.append(f"{path.relative_to(ROOT)}: section {section!r} of {match.group(1)}")
    assert not missing, missing[:20]


def test_one_helper_import_style_in_tests():
    """Tests reach their shared helpers one way: ``from tests.<folder> import ...`` (no bare sibling imports that
    work only because pytest put the test's folder on ``sys.path``)."""
    helpers = {p.stem for p in (ROOT / "tests").rglob("*.py") if not p.name.startswith(("test_", "conftest"))}
    offenders = []
    for path in (ROOT / "tests").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            if isinstance(node, ast.ImportFrom) and node.level > 0:
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno} (relative import)")
            offenders += [f"{path.relative_to(ROOT)}:{node.lineno} ({n})" for n in names if n.split(".")[0] in helpers]
    assert not offenders, offenders


def test_nothing_below_the_top_imports_the_package_itself():
    """Issue 26.2: a module of the package imports what it needs from where it lives (``sb3_safe.ppo_lag``,
    ``sb3_safe.version``), never ``sb3_safe`` itself, which imports everything."""
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        if path == PACKAGE / "__init__.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            top = isinstance(node, ast.Import) and any(alias.name == "sb3_safe" for alias in node.names)
            if top or (isinstance(node, ast.ImportFrom) and node.level == 0 and node.module == "sb3_safe"):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not offenders, offenders


def _folder(module: str) -> str:
    """The first-level part of ``sb3_safe`` a module belongs to (``sb3_safe.common.costs`` -> ``common``)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_no_import_cycles_between_folders():
    """Issue 26.2: the first-level folders and modules of ``sb3_safe`` import each other without a loop (the
    deprecated aliases look their target up when used, so they add no edge)."""
    graph: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        source = _folder(name)
        for target in _imports(path):
            folder = _folder(target)
            if source not in ("__init__", folder) and folder != "__init__":
                graph.setdefault(source, set()).add(folder)
    state: dict[str, int] = {}

    def visit(node, stack):
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                raise AssertionError("folder import loop: " + " -> ".join([*stack, node, nxt]))
            if nxt not in state:
                visit(nxt, [*stack, node])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])


#: classes in callbacks/ that are not callbacks, and why they live there
CALLBACK_COMPANIONS = {"ResumeSession": "makes a run's ResumeCallback and reads its history for result.json"}


def test_callbacks_hold_callbacks():
    """Issue 26.2: every public class defined in ``sb3_safe/callbacks/`` is an SB3 ``BaseCallback`` (the schedules
    and the episode-batch algorithms live in ``sb3_safe.marathon``)."""
    import importlib

    from stable_baselines3.common.callbacks import BaseCallback

    others = []
    for path in sorted((PACKAGE / "callbacks").glob("*.py")):
        module = importlib.import_module(_module_name(path))
        if module.__name__ != _module_name(path):  # a deprecated alias of a module that moved
            continue
        for name, obj in vars(module).items():
            if inspect.isclass(obj) and obj.__module__ == module.__name__ and not name.startswith("_"):
                if not issubclass(obj, BaseCallback) and name not in CALLBACK_COMPANIONS:
                    others.append(f"{module.__name__}.{name}")
    assert not others, others
