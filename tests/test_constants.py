"""Constants imported, not retyped: the package's source read as Python syntax trees.

A column of the packed arrays written as a number (``J[:, 18]`` for ``C_KIND``), a control
law's code written as a number, or a named constant given its value again in a second
module goes wrong silently the day the layout, the codes or the value change (the loop's
status ``NONFINITE`` was -1000 where the kernels' was -1)."""
from __future__ import annotations

import ast
import collections
from pathlib import Path

import kinedyn

SRC = Path(kinedyn.__file__).parent
# Names of the packed arrays of kinedyn.compiled in the modules that use them: J (n, NJ)
# and G (NG,), the controller model's Jc, Gc; a stack's Js (R, n, NJ) and Gs (R, NG), whose
# single index, like J's, is not a column.
PACKED_2D = {"J", "Jc", "Js", "Gs"}
PACKED_1D = {"G", "Gc"}


def _modules():
    for path in sorted(SRC.rglob("*.py")):
        yield path.relative_to(SRC).as_posix(), ast.parse(path.read_text())


def _uses_packed_arrays(tree) -> bool:
    """The module imports from kinedyn.compiled (elsewhere ``J`` is a Jacobian or an
    inertia)."""
    return any(isinstance(node, ast.ImportFrom) and node.module == "kinedyn.compiled"
               for node in ast.walk(tree))


def _number(node) -> bool:
    return (isinstance(node, ast.Constant) and isinstance(node.value, (int, float))
            and not isinstance(node.value, bool))


def _literal_column(index) -> bool:
    """A column written as a number: ``18``, ``12:15``, ``:3``."""
    if isinstance(index, ast.Slice):
        return any(b is not None and _number(b) for b in (index.lower, index.upper))
    return _number(index)


def _array_name(node) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):  # compiled(robot).J, c.G
        return node.attr
    return None


def literal_columns(modules=None):
    """``(module, line, code)`` of every packed-array column index written as a number
    (in the package, or in ``modules``: ``(name, tree)`` pairs)."""
    found = []
    for name, tree in modules or _modules():
        if not _uses_packed_arrays(tree):
            continue
        for node in ast.walk(tree):
            if not isinstance(node, ast.Subscript):
                continue
            array = _array_name(node.value)
            index = node.slice
            if array in PACKED_2D:
                # a single index of a 2-D array is its row (a joint): only a tuple's last
                # entry is a column
                column = index.elts[-1] if isinstance(index, ast.Tuple) else None
            elif array in PACKED_1D:
                column = index.elts[-1] if isinstance(index, ast.Tuple) else index
            else:
                continue
            if column is not None and _literal_column(column):
                found.append((name, node.lineno, ast.unparse(node)))
    return found


def literal_law_codes(modules=None):
    """``(module, line, code)`` where a controller code is written as a number: a class's
    ``code = 2``, or ``ctrl == 0``, ``controller.code == 5``."""
    found = []
    for name, tree in modules or _modules():
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef):
                for stmt in node.body:
                    if (isinstance(stmt, ast.Assign) and _number(stmt.value)
                            and any(isinstance(t, ast.Name) and t.id == "code"
                                    for t in stmt.targets)):
                        found.append((name, stmt.lineno, ast.unparse(stmt)))
            elif isinstance(node, ast.Compare):
                sides = [node.left, *node.comparators]
                if (any(_array_name(s) in ("code", "ctrl") for s in sides)
                        and any(_number(s) for s in sides)):
                    found.append((name, node.lineno, ast.unparse(node)))
    return found


def _numeric_expression(node) -> bool:
    """A number, or arithmetic on numbers and ``pi`` (a value typed, not a name bound)."""
    if _number(node):
        return True
    if isinstance(node, ast.UnaryOp):
        return _numeric_expression(node.operand)
    if isinstance(node, ast.BinOp):
        return _numeric_expression(node.left) and _numeric_expression(node.right)
    return ast.unparse(node) in ("pi", "np.pi", "math.pi")


def retyped_constants(modules=None):
    """Public module-level constants (upper case) given a numeric value in more than one
    module: ``{name: [module, ...]}``."""
    where = collections.defaultdict(list)
    for name, tree in modules or _modules():
        for stmt in tree.body:
            if not isinstance(stmt, ast.Assign):
                continue
            for target in stmt.targets:
                pairs = []
                if isinstance(target, ast.Name):
                    pairs = [(target, stmt.value)]
                elif isinstance(target, ast.Tuple) and isinstance(stmt.value, ast.Tuple):
                    pairs = list(zip(target.elts, stmt.value.elts))
                for t, value in pairs:
                    if (isinstance(t, ast.Name) and t.id.isupper() and not t.id.startswith("_")
                            and _numeric_expression(value)):
                        where[t.id].append(name)
    return {k: v for k, v in where.items() if len(v) > 1}


def test_packed_array_columns_are_named():
    assert literal_columns() == []


def test_control_law_codes_are_named():
    assert literal_law_codes() == []


def test_no_constant_is_retyped_in_another_module():
    assert retyped_constants() == {}


def test_the_checks_see_what_they_look_for():
    """Each check flags the forms it is for, and passes the named ones."""
    def one(source, name="m.py"):
        return [(name, ast.parse(source))]

    cols = literal_columns(one(
        "from kinedyn.compiled import C_KIND, G_TOOL_P\n"
        "a = J[:, 18]\nb = c.G[12:15]\nd = m.G[:3]\ne = Js[b, i, 19]\n"
        "ok = J[:, C_KIND] + c.G[G_TOOL_P:G_TOOL_P + 3] + J[3, C_KIND] + c.J[:k + 1]\n"))
    assert [line for _, line, _ in cols] == [2, 3, 4, 5]
    assert literal_columns(one("import numpy\na = J[:, 18]\n")) == []  # another J
    codes = literal_law_codes(one("class P:\n    code = 2\nclass Q:\n    code = K.PD\n"
                                  "x = ctrl != 0\ny = c.code == 5\nz = ctrl == NONE\n"))
    assert [line for _, line, _ in codes] == [2, 5, 6]
    two = one("FLAG = 1\nTURN = 2.0 * pi\nA, B = 0, 1\nNAMES = ('a',)\n", "a.py") + one(
        "FLAG = 1\nTURN = 2.0 * np.pi\nB = 1\nNAMES = ('a',)\nA = K.A\n", "b.py")
    assert retyped_constants(two) == {"FLAG": ["a.py", "b.py"], "TURN": ["a.py", "b.py"],
                                      "B": ["a.py", "b.py"]}
