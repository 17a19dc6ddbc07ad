"""The ``kinedyn`` command (also ``python -m kinedyn``): a thin layer over the public API.

Every subcommand takes a MODEL, which is a built-in name (``kinedyn models``, whose factory
parameters ``--param NAME=VALUE`` sets) or a path to a URDF file (``--tip LINK``). Joint
values are in rad and m, or degrees for revolute joints with ``--deg``; values outside the
joint limits are reported on stderr. Bad input exits with status 1 and a one-line message,
never a traceback; ``--json`` output is always in rad and m.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import pkgutil
import sys
import time
import warnings
from typing import Sequence

import numpy as np

import kinedyn as kd
from kinedyn import commands
from kinedyn.spatial import matrix_to_rpy, rpy_to_matrix, make_pose


class CliError(Exception):
    """A user error detected by the command line itself."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse exits 2 with usage; the contract says 1 line, 1
        raise CliError(f"{self.prog}: {message}")


def _is_urdf(spec: str) -> bool:
    return spec.endswith((".urdf", ".xml")) or "/" in spec


def _robot_of(args) -> "kd.Robot":
    """The robot a subcommand's MODEL, ``--tip`` and ``--param`` arguments name: a built-in
    (with its factory's ``--param NAME=VALUE``) or a URDF file (with ``--tip``).

    The one way every subcommand builds its robot, so that no subcommand can take a model
    option and drop it: ``args`` must come from a parser given ``model_arg`` (reading the
    options as attributes, not with defaults, makes a parser without them fail loudly).
    """
    spec, tip, params = args.model, args.tip, args.param
    if _is_urdf(spec):
        if params:
            raise CliError(f"--param applies to built-in models only; a URDF's values are "
                           f"in the file ({spec})")
        try:
            return kd.Robot.from_urdf(spec, tip=tip)
        except kd.ModelError as exc:
            # The library speaks of its keyword tip=; here the user typed --tip.
            text = str(exc).replace("(pass tip=)", "(pass --tip LINK)")
            if tip is not None and getattr(exc, "element", None) == tip:
                text = f"--tip {tip!r}: {text}"
            raise CliError(text) from None
    if tip is not None:
        raise CliError("--tip applies to URDF files only")
    return kd.models.load(spec, **_params(spec, params or ()))


_TRUE, _FALSE = ("1", "true", "yes", "on"), ("0", "false", "no", "off")


def _params(model: str, items: Sequence[str]) -> dict:
    """``--param NAME=VALUE ...`` as the keyword arguments of the model's factory, each
    value read as the type of the parameter's default (a number unless it is a flag)."""
    if not items:
        return {}
    known = dict(kd.models.parameters(model))  # ModelError for an unknown model
    known.pop("symbolic", None)  # symbols are for `kinedyn derive`, not for numbers
    out = {}
    for item in items:
        name, sep, text = item.partition("=")
        name, text = name.strip(), text.strip()
        if not sep or not name or not text:
            raise CliError(f"--param {item!r}: expected NAME=VALUE, such as l1=0.26")
        if name not in known:
            raise CliError(f"--param {name}: {model} has no parameter {name!r}; its "
                           f"parameters: {', '.join(known) or 'none'}")
        if name in out:
            raise CliError(f"--param {name}: given twice")
        default = known[name]
        if isinstance(default, bool):
            if text.lower() not in _TRUE + _FALSE:
                raise CliError(f"--param {name}: expected true or false, given {text!r}")
            out[name] = text.lower() in _TRUE
            continue
        if isinstance(default, str):
            out[name] = text
            continue
        try:
            value = float(text)
        except ValueError:
            raise CliError(f"--param {name}: expected a number, given {text!r}") from None
        if not np.isfinite(value):
            raise CliError(f"--param {name}: expected a finite number, given {text!r}")
        if isinstance(default, int):
            if value != int(value):
                raise CliError(f"--param {name}: expected an integer, given {text!r}")
            value = int(value)
        out[name] = value
    return out


def _param_text(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return _num(v)
    return str(v)


def _vector(values, n: int, name: str) -> np.ndarray:
    if values is None:
        return np.zeros(n)
    if len(values) != n:
        raise CliError(f"{name} needs {n} values (one per joint), given {len(values)}")
    v = np.array(values, dtype=float)
    bad = ~np.isfinite(v)
    if bad.any():
        i = int(np.argmax(bad))
        raise CliError(f"{name}: non-finite value {values[i]} for joint {i + 1}")
    return v


def _to_si(robot, v: np.ndarray, deg: bool) -> np.ndarray:
    """Joint values as typed (degrees for revolute joints with ``--deg``) in rad and m."""
    if not deg:
        return v
    rev = np.array([k == "revolute" for k in robot.kinds])
    return np.where(rev, np.deg2rad(v), v)


def _from_si(robot, v, deg: bool) -> np.ndarray:
    """The inverse of :func:`_to_si`, over the last axis."""
    v = np.asarray(v, dtype=float)
    if not deg:
        return v
    rev = np.array([k == "revolute" for k in robot.kinds])
    return np.where(rev, np.rad2deg(v), v)


def _units(robot, deg: bool = False, per: str = "") -> str:
    """The unit of the joint values: ``rad`` (``deg``) for all-revolute arms, ``m`` for
    all-prismatic ones, both only when the arm has both; ``per`` a time unit suffix."""
    kinds = set(robot.kinds)
    ang = ("deg" if deg else "rad") + per
    if kinds == {"revolute"}:
        return ang
    if kinds == {"prismatic"}:
        return "m" + per
    return f"{ang} or m{per}"


def _by_kind(robot, revolute: str, prismatic: str) -> str:
    kinds = set(robot.kinds)
    if kinds == {"revolute"}:
        return revolute
    if kinds == {"prismatic"}:
        return prismatic
    return f"{revolute} or {prismatic}"


def _available_memory() -> int | None:
    """Bytes a new allocation can have without swapping (Linux's MemAvailable, else the
    free physical pages), or None where the system does not say."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _gib(nbytes: float) -> str:
    return f"{nbytes / 2**30:.3g} GiB"


def _check_memory(nbytes: float, what: str, fix: str) -> None:
    """A CliError when the arrays of ``what`` (about ``nbytes``) would not fit in memory:
    said before they are allocated, because Linux lets an allocation of more than there is
    succeed and then kills the process as its pages are written. Half of what is available,
    so that the copies the computation makes fit too."""
    available = _available_memory()
    if available is not None and nbytes > available / 2:
        raise CliError(f"{what} needs about {_gib(nbytes)} of memory, and {_gib(available)} "
                       f"is available: {fix}")


def _figure_path(path: str, option: str) -> str:
    """``path`` when matplotlib writes the format its extension names; else a CliError
    naming the formats it writes (matplotlib's own ValueError would surface as an internal
    error after the work is done, and a path with no extension would be written to
    ``path.png``, not to ``path``)."""
    try:
        from matplotlib.backend_bases import FigureCanvasBase
    except ImportError:
        raise CliError(f"{option} needs matplotlib: pip install 'kinedyn[plot]'") from None
    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    ext = os.path.splitext(path)[1].lstrip(".").lower()
    if ext not in formats:
        given = f"matplotlib cannot write .{ext} files" if ext else "no file extension"
        raise CliError(f"{option} {path!r}: {given}; give one of "
                       f"{', '.join('.' + f for f in formats)}")
    return path


def _save_figure(fig, path: str, option: str) -> None:
    """``fig`` written to ``path`` (checked by :func:`_figure_path`); a format whose writer
    needs a tool that is missing (.pgf needs LaTeX) is the user's to fix, so a one-line
    error rather than an internal one."""
    try:
        fig.savefig(path, dpi=110)
    except (RuntimeError, ValueError) as exc:
        raise CliError(f"{option} {path!r}: matplotlib could not write it: {exc}") from None


def _warn(message: str) -> None:
    print(f"kinedyn: warning: {message}", file=sys.stderr)


def _warn_limits(robot, q: np.ndarray, deg: bool) -> None:
    """One warning line per joint value outside its limits, in the units typed; a hint at
    --deg when the angles look like degrees."""
    violations = robot.limit_violations(q)
    if not violations:
        return
    kinds = dict(zip(robot.joint_names, robot.kinds))
    for name, value, lower, upper in violations:
        rev = kinds[name] == "revolute"
        f = np.rad2deg if (deg and rev) else float
        unit = ("deg" if deg else "rad") if rev else "m"
        _warn(f"joint {name!r}: q = {_num(f(value), 6)} {unit} is outside its limits "
              f"[{_num(f(lower), 6)}, {_num(f(upper), 6)}] {unit}")
    rev_q = [abs(v) for v, k in zip(q, robot.kinds) if k == "revolute"]
    if not deg and rev_q and max(rev_q) > 2 * np.pi:
        _warn("some angles are larger than 2 pi: if they are in degrees, pass --deg")


def _num(x, digits: int = 6) -> str:
    """``x`` to ``digits`` significant digits, never ``-0``."""
    text = f"{float(x):.{digits}g}"
    return "0" if float(text) == 0.0 else text


def _fmt(a, digits: int = 6) -> str:
    # Rounding to the printed digits first, then adding 0.0, turns every -0.0 (and every
    # tiny negative round-off that would print as -0.000000) into 0.
    a = np.round(np.asarray(a, dtype=float), digits) + 0.0
    return np.array2string(a, precision=digits, suppress_small=True, max_line_width=100,
                           floatmode="fixed")


def _plain(x):
    """``x`` for JSON, every -0.0 made 0.0."""
    if isinstance(x, float):
        return x + 0.0
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x


def _emit(args, data: dict, text: str) -> None:
    if getattr(args, "json", False):
        print(json.dumps(_plain(data), indent=2))
    else:
        print(text)


def _frames(robot) -> str:
    return f"base frame {robot.base_name!r}, tip frame {robot.tip_name!r}"


# -- subcommands ---------------------------------------------------------------------------
def cmd_models(args) -> None:
    rows = []
    for name in kd.models.names():
        r = kd.models.load(name)
        notes = getattr(r, "notes", "") or ""
        rows.append({"name": name, "dof": r.n, "joints": r.kind_string, "base": r.base_name,
                     "tip": r.tip_name, "notes": notes, "source": r.source,
                     "parameters": {k: v for k, v in dict(kd.models.parameters(name)).items()
                                    if k != "symbolic"}})
    if args.json:
        print(json.dumps(_plain(rows), indent=2, default=str))
        return
    w = max(len(r["name"]) for r in rows)
    wj = max(6, max(len(r["joints"]) for r in rows))
    wb = max(4, max(len(r["base"]) for r in rows))
    wt = max(3, max(len(r["tip"]) for r in rows))
    print(f"{'name':<{w}}  dof  {'joints':<{wj}}  {'base':<{wb}}  {'tip':<{wt}}  source")
    for r in rows:
        print(f"{r['name']:<{w}}  {r['dof']:>3}  {r['joints']:<{wj}}  {r['base']:<{wb}}  "
              f"{r['tip']:<{wt}}  {r['source']}")
        if r["notes"]:
            print(f"{'':<{w}}  {r['notes']}")
        params = " ".join(f"{k}={_param_text(v)}" for k, v in r["parameters"].items())
        if params:
            print(f"{'':<{w}}  parameters (--param): {params}")


def cmd_fk(args) -> None:
    robot = _robot_of(args)
    q = _to_si(robot, _vector(args.q, robot.n, "--q"), args.deg)
    _warn_limits(robot, q, args.deg)
    X = kd.fk(robot, q)
    rpy = matrix_to_rpy(X[:3, :3])
    data = {"robot": robot.name, "base": robot.base_name, "tip": robot.tip_name,
            "q": q.tolist(), "pose": X.tolist(), "position": X[:3, 3].tolist(),
            "rpy": rpy.tolist()}
    ang = "deg" if args.deg else "rad"
    text = (f"{robot.name}: end-effector frame {robot.tip_name!r} in base frame "
            f"{robot.base_name!r} at q = {_fmt(_from_si(robot, q, args.deg), 4)} "
            f"[{_units(robot, args.deg)}]\n"
            f"pose X_BE =\n{_fmt(X)}\n"
            f"position [m]   = {_fmt(X[:3, 3])}\n"
            f"rpy [{ang}]      = {_fmt(np.rad2deg(rpy) if args.deg else rpy)}  "
            "(R = Rz(yaw) Ry(pitch) Rx(roll))")
    _emit(args, data, text)


def cmd_ik(args) -> None:
    robot = _robot_of(args)
    pos = np.array(args.pos, dtype=float)
    if not np.all(np.isfinite(pos)):
        raise CliError(f"--pos: non-finite value in {args.pos}")
    if args.rpy is not None:
        if len(pos) != 3:
            raise CliError(f"--rpy needs a 3-D position --pos x y z, given {len(pos)} values")
        rpy = np.array(args.rpy, dtype=float)
        if not np.all(np.isfinite(rpy)):
            raise CliError(f"--rpy: non-finite value in {args.rpy}")
        target = make_pose(rpy_to_matrix(np.deg2rad(rpy) if args.deg else rpy), pos)
    else:
        target = pos
    # The start of the numerical solver; for --all, the solutions are ordered by their
    # distance to it (nearest first).
    q0 = None if args.q0 is None else _to_si(robot, _vector(args.q0, robot.n, "--q0"),
                                             args.deg)
    if args.all:
        _ik_all(args, robot, target, q0)
        return
    res = kd.ik(robot, target, q0, position_only=args.rpy is None, seed=args.seed,
                respect_limits=not args.no_limits)
    q = np.asarray(res.q)
    data = {"robot": robot.name, "base": robot.base_name, "tip": robot.tip_name,
            "q": q.tolist(), "success": bool(res.success),
            "iterations": int(res.iterations), "residual": float(res.residual),
            "message": res.message}
    text = (f"{robot.name}: {'converged' if res.success else 'FAILED'}: {res.message}\n"
            f"{_frames(robot)}\n"
            f"q [{_units(robot, args.deg)}] = {_fmt(_from_si(robot, q, args.deg))}\n"
            f"residual = {_num(res.residual, 3)}, iterations = {int(res.iterations)}")
    _emit(args, data, text)
    if not res.success:  # the best attempt is printed above; the status says it failed
        raise CliError(f"ik found no solution for {robot.name}: {res.message}")


def _ik_all(args, robot, target, q0=None) -> None:
    try:
        every = kd.ik_analytic(robot, target, respect_limits=False, near=q0)
    except kd.ModelError as exc:
        # No closed form (or none for this model): the library points at kd.ik, which is
        # this command without --all.
        text = str(exc).replace("use kd.ik (numerical) instead", "drop --all to use the "
                                "numerical solver")
        if "drop --all" not in text:
            text += " (drop --all to use the numerical solver)"
        raise CliError(f"--all: {text}") from None
    except kd.ShapeError as exc:
        if args.rpy is None and exc.name == "target":
            raise CliError(f"--all for {robot.name} needs a full pose: add --rpy r p y "
                           f"({exc})") from None
        raise
    if args.no_limits:
        sols, note = every, "joint limits ignored"
    else:
        try:
            sols = kd.ik_analytic(robot, target, near=q0)
        except kd.JointLimitError as exc:
            text = str(exc).replace("pass respect_limits=False", "pass --no-limits")
            if "--no-limits" not in text:
                text += " (pass --no-limits to get them all)"
            raise CliError(text) from None
        note = f"{len(sols)} of {len(every)} within the joint limits"
    sols, every = np.asarray(sols), np.asarray(every)
    data = {"robot": robot.name, "base": robot.base_name, "tip": robot.tip_name,
            "solutions": sols.tolist(), "all_solutions": every.tolist(),
            "respect_limits": not args.no_limits}
    if q0 is not None:
        note += ", nearest --q0 first"
        data["q0"] = q0.tolist()
    lines = [f"{robot.name}: {len(sols)} closed-form solution(s) [{_units(robot, args.deg)}]"
             f", {note}", f"{_frames(robot)}"]
    lines += [f"  {i + 1}: {_fmt(_from_si(robot, s, args.deg))}" for i, s in enumerate(sols)]
    _emit(args, data, "\n".join(lines))


def cmd_dynamics(args) -> None:
    robot = _robot_of(args)
    if args.params_file is not None:  # an estimate of `kinedyn identify --out`
        from kinedyn.identification.data import load_estimate

        try:
            robot = load_estimate(args.params_file).apply(robot)
        except kd.ArgumentError as exc:
            raise CliError(f"--params-file {args.params_file}: "
                           f"{str(exc).split(': ', 1)[1]}") from None
    q = _to_si(robot, _vector(args.q, robot.n, "--q"), args.deg)
    qd = _to_si(robot, _vector(args.qd, robot.n, "--qd"), args.deg)
    qdd = _to_si(robot, _vector(args.qdd, robot.n, "--qdd"), args.deg)
    _warn_limits(robot, q, args.deg)
    M = kd.mass_matrix(robot, q)
    C = kd.coriolis_matrix(robot, q, qd)
    g = kd.gravity_vector(robot, q)
    tau = kd.rnea(robot, q, qd, qdd)
    K, P = float(kd.kinetic_energy(robot, q, qd)), float(kd.potential_energy(robot, q))
    data = {"robot": robot.name, "base": robot.base_name, "tip": robot.tip_name,
            "q": q.tolist(), "qd": qd.tolist(), "qdd": qdd.tolist(),
            "M": M.tolist(), "C": C.tolist(), "g": g.tolist(), "tau": tau.tolist(),
            "kinetic_energy": K, "potential_energy": P}
    deg = args.deg
    out = lambda v: _fmt(_from_si(robot, v, deg), 4)  # noqa: E731 - the values as typed
    torque = _by_kind(robot, "N m", "N")
    text = (f"{robot.name}: M(q) qdd + C(q, qd) qd + g(q) = tau ({_frames(robot)})\n"
            f"q [{_units(robot, deg)}] = {out(q)}, qd [{_units(robot, deg, '/s')}] = "
            f"{out(qd)}, qdd [{_units(robot, deg, '/s^2')}] = {out(qdd)}\n"
            f"M(q) [{_by_kind(robot, 'kg m^2', 'kg')}] =\n{_fmt(M)}\n"
            f"C(q, qd) (Christoffel) [{_by_kind(robot, 'kg m^2/s', 'kg/s')}] =\n{_fmt(C)}\n"
            f"g(q) [{torque}] = {_fmt(g)}\ntau [{torque}]  = {_fmt(tau)}\n"
            f"K = {_num(K)} J, P = {_num(P)} J")
    _emit(args, data, text)


# Built-ins whose parameters can be sympy symbols: `kinedyn derive` shows them in symbols.
SYMBOLIC_MODELS = ("planar2r", "planar3r")


def cmd_derive(args) -> None:
    if args.model in SYMBOLIC_MODELS and not (args.numeric or args.param or args.tip):
        robot = kd.models.load(args.model, symbolic=True)
    else:  # any model option asks for that robot's numbers (and --tip is checked there)
        robot = _robot_of(args)
    t0 = time.perf_counter()
    dyn = kd.symbolic.derive(robot, simplify=not args.no_simplify, snap=not args.no_snap)
    dt = time.perf_counter() - t0
    if args.json:
        # Expressions as sympy prints them, which sympy.sympify reads back; the symbols'
        # names are those of q, qd and parameters.
        text = lambda e: str(e)  # noqa: E731
        data = {"robot": robot.name, "base": robot.base_name, "tip": robot.tip_name,
                "n": dyn.n, "q": [text(x) for x in dyn.q], "qd": [text(x) for x in dyn.qd],
                "parameters": [text(x) for x in dyn.parameters],
                "M": [[text(dyn.M[i, j]) for j in range(dyn.n)] for i in range(dyn.n)],
                "C": [[text(dyn.C[i, j]) for j in range(dyn.n)] for i in range(dyn.n)],
                "g": [text(dyn.g[i]) for i in range(dyn.n)], "K": text(dyn.K),
                "P": text(dyn.P), "L": text(dyn.L), "simplified": bool(dyn.simplified),
                "latex": dyn.latex(steps=args.steps), "seconds": dt}
        print(json.dumps(data, indent=2))
        return
    if args.latex:
        print(dyn.latex(steps=args.steps))
        return
    print(dyn.text(steps=args.steps))
    print(f"(derived in {dt:.2f} s)")


def cmd_bench(args) -> None:
    from kinedyn import _selfbench  # its timing helpers load only for this command

    for line in _selfbench.run(models=args.models or ["planar2r", "puma560", "panda"]):
        print(line)


def cmd_warmup(args) -> None:
    # KINEDYN_WARMUP_JOBS: a comma-separated subset (tests and CI images).
    jobs = [j.strip() for j in os.environ.get("KINEDYN_WARMUP_JOBS", "").split(",") if j.strip()]
    res = kd.warmup(processes=args.processes, progress=not args.no_progress, jobs=jobs or None)
    print(res)
    if not res.success:
        raise SystemExit(1)


def cmd_tour(args) -> None:
    from kinedyn import tour  # the tour builds every model: only for this command

    with tour.prewarm():  # a second process compiles the later sections meanwhile
        for block in tour.sections():
            print(block)
            print()


# -- parser --------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="kinedyn", description="Kinematics and dynamics of robot manipulators. "
                "MODEL is a built-in robot (see 'kinedyn models') or a URDF file.")
    p.add_argument("--version", action="version", version=f"kinedyn {kd.__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    s = sub.add_parser("tour", help="a guided run over the built-in models, with real numbers")
    s.set_defaults(fn=cmd_tour)

    s = sub.add_parser("warmup", help="compile every kernel for this machine now, once, "
                       "with progress (later runs load them)")
    s.add_argument("--processes", type=int, help="worker processes (default: the cores)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(fn=cmd_warmup)

    s = sub.add_parser("models", help="list the built-in robots")
    s.add_argument("--json", action="store_true", help="print JSON")
    s.set_defaults(fn=cmd_models)

    def model_arg(s, json: bool = True, param_help: str = ""):
        """MODEL and the model options every subcommand that takes a model has (read by
        :func:`_robot_of`), and ``--json`` unless the subcommand prints no JSON."""
        s.add_argument("model", metavar="MODEL", help="built-in name or URDF path")
        s.add_argument("--tip", help="end-effector link of a URDF (default: end of the chain)")
        s.add_argument("--param", nargs="+", action="extend", metavar="NAME=VALUE",
                       help="a built-in model's factory parameters, e.g. --param l1=0.26 "
                       f"m2=2.05 (see 'kinedyn models'){param_help}")
        if json:
            s.add_argument("--json", action="store_true", help="print JSON (always rad and m)")

    s = sub.add_parser("fk", help="forward kinematics: the end-effector pose at q")
    model_arg(s)
    s.add_argument("--q", type=float, nargs="+",
                   help="joint positions [rad or m] (default 0)")
    s.add_argument("--deg", action="store_true",
                   help="revolute joint positions in degrees (prismatic ones stay in m); "
                   "the rpy printed in degrees")
    s.set_defaults(fn=cmd_fk)

    s = sub.add_parser("ik", help="inverse kinematics for a target position (and orientation)")
    model_arg(s)
    s.add_argument("--pos", type=float, nargs="+", required=True,
                   help="target position x y z [m] (x y for planar arms)")
    s.add_argument("--rpy", type=float, nargs=3,
                   help="target roll pitch yaw [rad] ([deg] with --deg)")
    s.add_argument("--all", action="store_true", help="every closed-form solution")
    s.add_argument("--no-limits", action="store_true",
                   help="ignore joint limits (keep solutions outside them)")
    s.add_argument("--seed", type=int, default=0, help="seed of the numerical solver")
    s.add_argument("--q0", type=float, nargs="+", metavar="Q",
                   help="start of the numerical solver [rad or m] ([deg] for revolute "
                   "joints with --deg), one value per joint; with --all, the solutions "
                   "are listed nearest it first")
    s.add_argument("--deg", action="store_true",
                   help="--rpy in degrees, and the revolute joints of the solutions printed "
                   "in degrees (prismatic ones in m)")
    s.set_defaults(fn=cmd_ik)

    s = sub.add_parser("dynamics", help="M, C, g and tau at a state")
    model_arg(s)
    s.add_argument("--q", type=float, nargs="+", help="joint positions [rad or m]")
    s.add_argument("--qd", type=float, nargs="+", help="joint velocities [rad/s or m/s]")
    s.add_argument("--qdd", type=float, nargs="+", help="joint accelerations")
    s.add_argument("--deg", action="store_true",
                   help="revolute joint positions, rates and accelerations in degrees")
    s.add_argument("--params-file", metavar="FILE",
                   help="the inertial parameters of an estimate written by 'kinedyn identify "
                   "--out' (an ols/wls estimate: the model's own moved the least to match it)")
    s.set_defaults(fn=cmd_dynamics)

    s = sub.add_parser("derive", help="closed-form M, C, g by Euler-Lagrange")
    model_arg(s, param_help="; numbers, not symbols")
    s.add_argument("--latex", action="store_true", help="print a LaTeX fragment")
    s.add_argument("--steps", action="store_true", help="include the intermediate steps")
    s.add_argument("--numeric", action="store_true",
                   help="planar2r, planar3r: derive with their numbers rather than symbols")
    s.add_argument("--no-simplify", action="store_true", help="skip simplification")
    s.add_argument("--no-snap", action="store_true",
                   help="keep angles within 1e-6 rad of multiples of pi/12 as given")
    s.set_defaults(fn=cmd_derive)

    s = sub.add_parser("bench", help="time kinedyn's algorithms here (first call compiles)")
    s.add_argument("models", nargs="*", metavar="MODEL", help="built-in models to time")
    s.set_defaults(fn=cmd_bench)

    # The later floors' subcommands, one module each in kinedyn.commands (see there); they
    # import their heavy dependencies inside the command, so `kinedyn --help` stays fast.
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        importlib.import_module(f"kinedyn.commands.{info.name}").register(sub, model_arg)
    return p


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    _warn(_one_line(message))


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "fn", None):
            parser.print_help()
            return 1
        with warnings.catch_warnings():
            # The library's warnings (a mimic joint locked, ...) as one line each, not
            # Python's file:line form.
            warnings.showwarning = _show_warning
            args.fn(args)
        return 0
    except SystemExit as exc:  # --help, --version, or a command's own failure status
        return int(exc.code or 0) if isinstance(exc.code, int) else 1
    except BrokenPipeError:  # output piped into `head` and the like: not an error
        sys.stderr.close()
        return 0
    except (CliError, kd.KinedynError, OSError) as exc:
        print(f"kinedyn: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except MemoryError as exc:  # a size the checks before the work did not foresee
        print(f"kinedyn: error: out of memory ({_one_line(exc) or 'an allocation failed'}): "
              "ask for less (fewer samples, a shorter run, a lower rate)", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug; still one line, but say it is one
        print(f"kinedyn: internal error ({type(exc).__name__}): {_one_line(exc)}. Please "
              "report it.",
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    # `python -m kinedyn.cli` runs this file as `__main__`, a second copy of the module:
    # the subcommands raise `kinedyn.cli.CliError`, which this copy's handler would not
    # recognise (a user's mistake reported as an internal error). Run the real one.
    from kinedyn.cli import main as _main

    sys.exit(_main())
