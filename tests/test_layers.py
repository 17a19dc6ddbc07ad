"""The import graph of kinedyn runs one way (ARCHITECTURE.md): no cycle among its modules,
counting the imports made inside functions (which hide a cycle from Python but not from a
reader), and no floor importing one above it. Built from the source with ``ast``; nothing
is imported."""
from __future__ import annotations

import ast
import functools
from collections import defaultdict
from pathlib import Path

import pytest

import kinedyn

PKG = Path(kinedyn.__file__).parent

# The floors, lowest first; a module may import its own floor or lower ones only. A module
# belongs to the floor of its first component below ``kinedyn`` (``kinedyn.model.urdf`` to
# ``model``). ``kinedyn`` itself (``__init__``) is the face of the first floors: what ``import
# kinedyn`` loads (the later floors load on first access, through PEP 562, which this graph
# does not follow), so a later floor may use the public names.
FLOORS = [
    ("errors",),
    ("_validate", "_cache", "compiled"),
    ("kernels",),
    ("spatial",),
    ("model",),
    ("models",),
    ("_call",),
    ("kinematics", "dynamics"),
    ("symbolic", "trajectory", "kinedyn"),
    ("identification", "properties"),
    ("control",),
    ("plot", "view"),
    ("tour", "_selfbench", "_warmup"),
    ("cli", "commands", "__main__"),
]
RANK = {group: k for k, groups in enumerate(FLOORS) for group in groups}
# A module of its own floor (``kinedyn._progress``) that imports nothing of kinedyn is a leaf
# helper: below everything. One that imports kinedyn modules needs a place in FLOORS.
LEAF = -1
# The only floors that may print: the command line (everything below returns its text).
PRINTS = {"cli", "commands", "__main__"}


def _module_name(path: Path) -> str:
    parts = ["kinedyn", *path.relative_to(PKG).with_suffix("").parts]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


@functools.lru_cache(maxsize=None)
def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _targets(node, name: str, is_pkg: bool, known) -> list[str]:
    """The kinedyn modules one import statement of module ``name`` loads."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name.split(".")[0] == "kinedyn"]
    if node.level:  # relative: from the package of ``name``
        base = name.split(".") if is_pkg else name.split(".")[:-1]
        base = base[:len(base) - node.level + 1]
        module = ".".join(base + ([node.module] if node.module else []))
    else:
        module = node.module or ""
    if module.split(".")[0] != "kinedyn":
        return []
    # ``from kinedyn.a import b`` loads kinedyn.a.b when b is a module, else kinedyn.a
    return [f"{module}.{a.name}" if f"{module}.{a.name}" in known else module
            for a in node.names]


@functools.lru_cache(maxsize=None)
def import_graph() -> tuple[dict[str, set[str]], dict[tuple[str, str], int]]:
    """``(edges, where)``: module -> the kinedyn modules it imports anywhere in its source
    (module level, functions, methods), and the line of one such import."""
    modules = _modules()
    edges: dict[str, set[str]] = defaultdict(set)
    where: dict[tuple[str, str], int] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for t in _targets(node, name, path.name == "__init__.py", modules):
                    if t != name:
                        edges[name].add(t)
                        where.setdefault((name, t), node.lineno)
    return dict(edges), where


def _floor(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "kinedyn"


def _ranks(edges: dict[str, set[str]]) -> dict[str, int]:
    """Floor -> rank: FLOORS', or LEAF for an unlisted floor whose modules import nothing
    of kinedyn (an unlisted floor that does import kinedyn has none: the caller fails)."""
    ranks = dict(RANK)
    modules = _modules()
    for floor in {_floor(m) for m in modules} - set(RANK):
        if not any(edges.get(m) for m in modules if _floor(m) == floor):
            ranks[floor] = LEAF
    return ranks


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    nodes = sorted(set(edges) | {t for ts in edges.values() for t in ts})

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in nodes:
        if v not in index:
            visit(v)
    return out


def _describe(comp, edges, where) -> str:
    return "; ".join(f"{a}:{where[a, b]} imports {b}" for a in comp for b in sorted(edges[a])
                     if b in comp)


def test_the_graph_sees_imports_inside_functions():
    # the probe: kinedyn.tour imports the control floor's tour section inside a function
    edges, where = import_graph()
    assert "kinedyn.control._tour" in edges["kinedyn.tour"]
    assert where["kinedyn.tour", "kinedyn.control._tour"] > 1
    assert "kinedyn.errors" in edges["kinedyn.models"]
    unplaced = {_floor(m) for m in _modules()} - set(_ranks(edges))
    assert not unplaced, f"give {sorted(unplaced)} a floor in FLOORS"


def test_no_import_cycle_among_modules():
    edges, where = import_graph()
    cycles = _cycles(edges)
    assert not cycles, "import cycles: " + " | ".join(_describe(c, edges, where)
                                                     for c in cycles)


@pytest.mark.parametrize("pair", [
    ("kinedyn.model.robot", "kinedyn.models"), ("kinedyn.model.robot", "kinedyn.model.dh"),
    ("kinedyn.model.robot", "kinedyn.model.urdf"),
    ("kinedyn.identification.base", "kinedyn.identification._exact"),
    ("kinedyn.plot.figures", "kinedyn.control._tour"),
])
def test_the_cycles_of_the_issue_are_gone(pair):
    """Issue 18 named these: each pair's modules reach each other no more, directly or not
    (the package ``__init__`` a submodule belongs to does not count: Python runs it first
    in any case)."""
    edges, _ = import_graph()

    def reach(a: str) -> set[str]:
        seen, todo = set(), [a]
        while todo:
            for b in edges.get(todo.pop(), ()):
                if b not in seen:
                    seen.add(b)
                    todo.append(b)
        return seen

    a, b = pair
    assert not (b in reach(a) and a in reach(b)), pair
    # and the floors of the pair are ordered: model below models, control below plot
    fa, fb = _floor(a), _floor(b)
    assert not (fb in {_floor(m) for m in reach(a)} and fa in {_floor(m) for m in reach(b)}
                and fa != fb), pair


def test_floors_import_downwards():
    edges, where = import_graph()
    rank = _ranks(edges)
    up = [f"{a}:{where[a, b]} imports {b} ({_floor(a)} is below {_floor(b)})"
          for a, ts in sorted(edges.items()) for b in sorted(ts)
          if rank[_floor(b)] > rank[_floor(a)]]
    assert not up, "\n".join(up)


def test_no_cycle_among_floors():
    """Floors of one rank (kinematics and dynamics, identification and properties, ...) do
    not import each other both ways either; the command line (cli.py and its commands/) is
    one floor."""
    edges, _ = import_graph()
    one = {"commands": "cli", "__main__": "cli"}
    floor = lambda m: one.get(_floor(m), _floor(m))  # noqa: E731
    graph: dict[str, set[str]] = defaultdict(set)
    for a, ts in edges.items():
        graph[floor(a)].update(floor(b) for b in ts if floor(b) != floor(a))
    assert not _cycles(dict(graph)), _cycles(dict(graph))


def test_spatial_knows_no_robot_and_dynamics_no_control():
    edges, _ = import_graph()

    def floors_reached(floor: str) -> set[str]:
        todo = [m for m in edges if _floor(m) == floor]
        seen = set(todo)
        while todo:
            for b in edges.get(todo.pop(), ()):
                if b not in seen:
                    seen.add(b)
                    todo.append(b)
        return {_floor(m) for m in seen}

    assert not floors_reached("spatial") & {"model", "models", "_call", "kinematics",
                                            "dynamics"}
    assert not floors_reached("dynamics") & {"control", "identification", "properties",
                                             "trajectory", "plot", "tour", "cli"}
    # what `import kinedyn` loads stays on the first floors (no scipy optimisers, cvxpy,
    # matplotlib): the face imports nothing above its own floor
    rank = _ranks(edges)
    assert all(rank[_floor(b)] <= rank["kinedyn"] for b in edges["kinedyn"])


def test_nothing_below_the_command_line_prints():
    calls = []
    for name, path in _modules().items():
        if _floor(name) in PRINTS:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                    and node.func.id == "print"):
                calls.append(f"{name}:{node.lineno}")
    assert not calls, calls


@pytest.mark.parametrize("module", ["kinedyn.model", "kinedyn.model.parts", "kinedyn.model.dh",
                                    "kinedyn.model.urdf", "kinedyn.model.screws",
                                    "kinedyn.model.robot",
                                    "kinedyn.models", "kinedyn._call"])
def test_moved_names_are_where_the_modules_say(module):
    """Code moved to break the cycles: every module still has what its ``__all__`` lists,
    and the public names stay where users import them from."""
    import importlib

    mod = importlib.import_module(module)
    missing = [n for n in getattr(mod, "__all__", ()) if not hasattr(mod, n)]
    assert not missing, (module, missing)


def test_public_names_stay_where_users_import_them():
    from kinedyn import _call, model

    for name in ("Robot", "Joint", "Link", "DHRow", "robot_from_dh", "robot_from_urdf"):
        assert getattr(kinedyn.model, name) is getattr(model.robot, name), name
    assert kinedyn.Joint is model.parts.Joint and kinedyn.Robot.from_urdf.__doc__
    assert kinedyn.Robot.from_screws.__func__.__doc__ and model.robot.robot_from_screws
    # one name lookup, the same object everywhere
    assert kinedyn.as_robot is kinedyn.models.as_robot is _call.as_robot


def test_the_name_lookup_is_one_cached_function_in_models():
    """``kd.as_robot`` is the lookup of kinedyn.models, which loads a built-in once per name
    (the wrappers of every public function go through it) and names a bad argument."""
    from kinedyn import models

    ur5 = kinedyn.as_robot("ur5")
    assert kinedyn.as_robot("ur5") is ur5 is models.as_robot("ur5")
    assert ur5.name == "ur5" and kinedyn.as_robot(ur5) is ur5
    assert models.load("ur5") is not ur5  # load builds; the lookup keeps one
    with pytest.raises(kinedyn.ArgumentError, match="unknown built-in model 'ur6'; nearest: "
                                                    "ur5") as info:
        kinedyn.as_robot("ur6")
    assert info.value.name == "robot" and "ur6" not in models._BY_NAME
    with pytest.raises(kinedyn.ArgumentError, match="expected a kinedyn.Robot or a built-in "
                                                    "model name .*given list"):
        kinedyn.as_robot(["ur5"])
