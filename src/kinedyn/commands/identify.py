"""``kinedyn identify MODEL [--noise SIGMA] [--duration T] [--method ols|wls|physical]
[--seed S] [--json] [--out FILE]``: a simulated identification experiment on a robot.

The robot follows an optimised Fourier excitation; its torques come from ``kd.rnea`` plus
Gaussian noise; the base parameters are estimated and compared with the true ones.

``kinedyn identify MODEL --data FILE [--columns NAME=COL ...] [--cutoff HZ]
[--filter-order K] [--method ...] [--json] [--out FILE]``: the estimate from measured data,
a CSV or ``.npz`` file read by :func:`kinedyn.identification.read_experiment` (its module
docstring names the columns; with ``t`` and ``q`` but no ``qd``, ``qdd`` the filtering recipe
runs and is reported). ``--out`` writes the estimate as JSON, which
:func:`kinedyn.identification.load_estimate` and ``kinedyn dynamics --params-file`` read.
"""
from __future__ import annotations

import sys

METHODS = ("ols", "wls", "physical")

# The simulated experiment's options and their defaults (None in the parser, so that one
# given with --data, which they do not apply to, is told rather than ignored).
SIMULATION = {"noise": 0.1, "duration": 20.0, "rate": 100.0, "period": 10.0, "harmonics": 5,
              "iterations": 15, "seed": 0}


def register(sub, model_arg) -> None:
    s = sub.add_parser("identify", help="simulated identification experiment: excitation, "
                       "noisy torques, estimate of the base parameters against the truth")
    model_arg(s)
    s.add_argument("--noise", type=float,
                   help="standard deviation of the torque noise [N m or N] (default 0.1)")
    s.add_argument("--duration", type=float,
                   help="length of the experiment [s] (default 20)")
    s.add_argument("--rate", type=float, help="sampling rate [Hz] (default 100)")
    s.add_argument("--period", type=float,
                   help="period of the Fourier excitation [s] (default 10)")
    s.add_argument("--harmonics", type=int, help="harmonics per joint (default 5)")
    s.add_argument("--iterations", type=int,
                   help="optimiser iterations for the excitation (default 15; 0: random)")
    s.add_argument("--method", choices=METHODS, default="ols",
                   help="ordinary, weighted or physically consistent least squares")
    s.add_argument("--seed", type=int, help="seed of excitation and noise (default 0)")
    s.add_argument("--data", metavar="FILE",
                   help="estimate from measured data instead: a CSV (header row) or .npz "
                   "with columns q1..qn, qd1..qn, qdd1..qn, tau1..taun (or <joint>_q, "
                   "<joint>_qd, ...), or t, q1..qn and tau1..taun (qd, qdd then computed: "
                   "zero-phase Butterworth low-pass, central differences)")
    s.add_argument("--columns", nargs="+", action="extend", metavar="NAME=COL",
                   help="with --data: the file's column COL is NAME (q1, qd2, tau3, t, ...)")
    s.add_argument("--cutoff", type=float, metavar="HZ",
                   help="with --data and no qd/qdd: the low-pass cut-off [Hz] (default a "
                   "tenth of the sampling rate)")
    s.add_argument("--filter-order", type=int, default=4, metavar="K",
                   help="with --data and no qd/qdd: the Butterworth order (default 4)")
    s.add_argument("--decimate", type=int, metavar="K",
                   help="with --data and no qd/qdd: keep one filtered sample in K (default "
                   "rate / (2 cutoff), so that the std reported count the samples the "
                   "filter leaves independent; 1: all)")
    s.add_argument("--out", metavar="FILE",
                   help="write the estimate as JSON (base parameters with names and std; "
                   "theta for --method physical), for 'kinedyn dynamics --params-file'")
    s.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    s.set_defaults(fn=run)


def run(args) -> None:
    if args.data is not None:
        return run_data(args)
    for name in ("columns", "cutoff", "decimate"):
        if getattr(args, name) is not None:
            from kinedyn import cli
            raise cli.CliError(f"--{name} applies to --data only")
    for name, default in SIMULATION.items():
        if getattr(args, name) is None:
            setattr(args, name, default)
    import numpy as np

    import kinedyn as kd
    from kinedyn import cli
    from kinedyn.identification import base_parameters, fourier_excitation, identify

    for name, value, low in (("--noise", args.noise, 0), ("--duration", args.duration, None),
                             ("--rate", args.rate, None), ("--period", args.period, None),
                             ("--harmonics", args.harmonics, 1),
                             ("--iterations", args.iterations, 0), ("--seed", args.seed, 0)):
        ok = np.isfinite(value) and (value > 0 if low is None else value >= low)
        if not ok:
            need = "positive" if low is None else f">= {low}"
            raise cli.CliError(f"{name} must be {need}, given {value}")
    robot = cli._robot_of(args)
    n, samples = robot.n, args.duration * args.rate  # a float: it may be inf
    # q, qd, qdd and two torques, and the regressor's n x 10 n per sample [8 bytes each].
    cli._check_memory(8.0 * samples * (5 * n + 10 * n * n),
                      f"--duration {args.duration:g} s at --rate {args.rate:g} Hz "
                      f"({samples:.3g} samples of {n} joints)",
                      "shorten the experiment or lower the rate")
    show = not args.no_progress and not args.json and sys.stderr.isatty()
    bar = None
    if show:
        from tqdm import tqdm
        bar = tqdm(total=args.iterations + 2, desc="identify", file=sys.stderr, leave=False)
    step = (lambda *_: bar.update(1)) if bar is not None else None

    bp = base_parameters(robot)
    if step:
        step()
    ex = fourier_excitation(robot, period=args.period, harmonics=args.harmonics,
                            max_iter=args.iterations, optimize=args.iterations > 0,
                            seed=args.seed, base=bp, callback=step)
    t = np.arange(int(args.duration * args.rate)) / args.rate
    q, qd, qdd = ex(t)
    tau_true = kd.rnea(robot, q, qd, qdd)
    rng = np.random.default_rng(args.seed)
    tau = tau_true + rng.normal(0.0, args.noise, tau_true.shape)
    try:
        res = identify(robot, q, qd, qdd, tau, method=args.method, base=bp)
    except kd.ArgumentError as exc:
        if exc.name == "q":
            raise cli.CliError(f"{exc} (here: --duration {args.duration:g} s at --rate "
                               f"{args.rate:g} Hz is {len(t)} samples)") from None
        raise
    finally:
        if bar is not None:
            bar.close()
    true = bp(robot.inertial_parameters())
    # Held-out check: instants between the samples the estimate saw.
    Q, QD, QDD = ex(t[: max(1, len(t) // 4)] + 0.5 / args.rate)
    T = kd.rnea(robot, Q, QD, QDD)
    pred_err = float(np.linalg.norm(res.predict(Q, QD, QDD) - T) / max(np.linalg.norm(T),
                                                                        1e-300))
    z = np.abs(res.theta_base - true) / np.where(res.std > 0, res.std, np.inf)
    data = {"robot": robot.name, "method": res.method, "noise": args.noise,
            "duration": args.duration, "samples": len(t), "excitation_cond": ex.cond,
            "cond": res.cond, "success": bool(res.success), "message": res.message,
            "sigma": res.sigma.tolist(), "heldout_relative_error": pred_err,
            "within_2std": float(np.mean(z <= 2.0)),
            "base_parameters": [{"name": n_, "estimate": float(b), "std": float(s),
                                 "true": float(tr)}
                                for n_, b, s, tr in zip(bp.names, res.theta_base, res.std,
                                                        true)]}
    lines = [f"{robot.name}: simulated identification, {len(t)} samples over "
             f"{args.duration:g} s at {args.rate:g} Hz, torque noise {args.noise:g} N m",
             f"excitation: Fourier series, period {ex.period:g} s, {ex.harmonics} harmonics; "
             f"condition number of the base regressor {ex.cond_initial:.4g} -> {ex.cond:.4g} "
             f"({ex.iterations} iterations)",
             f"{bp.rank} base parameters of {bp.size}; method {res.method}: {res.message}",
             res.table(true),
             f"noise estimated per joint [N m or N]: {cli._fmt(res.sigma, 4)}",
             f"{100 * data['within_2std']:.0f} % of the estimates within 2 std of the truth; "
             f"held-out torques predicted to {100 * pred_err:.3g} % (relative, 2-norm)"]
    _physical(res, robot, data, lines)
    _write_out(args, res, robot, None, None, data, lines)
    cli._emit(args, data, "\n".join(lines))
    if not res.success:
        raise SystemExit(1)


def _write_out(args, res, robot, preprocessing, source, data, lines) -> None:
    if args.out is None:
        return
    from kinedyn import cli
    from kinedyn.identification.data import write_estimate

    try:
        write_estimate(args.out, res, robot, preprocessing=preprocessing, source=source)
    except OSError as exc:
        raise cli.CliError(f"--out {args.out}: cannot write: {exc.strerror}") from None
    data["out"] = args.out
    lines.append(f"estimate written to {args.out} (read back by kinedyn dynamics "
                 f"--params-file, kinedyn.identification.load_estimate)")


def _parse_columns(items) -> dict:
    from kinedyn import cli

    out = {}
    for item in items or ():
        name, sep, col = item.partition("=")
        if not sep or not name or not col:
            raise cli.CliError(f"--columns: NAME=COL expected (e.g. q1=pos_a), given {item!r}")
        out[name.strip()] = col.strip()
    return out


def run_data(args) -> None:
    """The estimate from a file of measurements: no truth to compare with, the robot's own
    parameters printed as the prior they are."""
    import numpy as np

    import kinedyn as kd
    from kinedyn import cli
    from kinedyn.identification import base_parameters, identify
    from kinedyn.identification.data import read_experiment

    given = [f"--{k}" for k in SIMULATION if getattr(args, k) is not None]
    if given:
        raise cli.CliError(f"{given[0]} sets the simulated experiment; with --data the "
                           "experiment is the file's")
    robot = cli._robot_of(args)
    try:
        ex = read_experiment(args.data, robot, columns=_parse_columns(args.columns),
                             cutoff=args.cutoff, order=args.filter_order,
                             decimate=args.decimate)
    except kd.ArgumentError as exc:
        # Said in the options typed: the library's argument names are not the CLI's.
        opt = {"path": "--data", "columns": "--columns", "cutoff": "--cutoff",
               "order": "--filter-order", "decimate": "--decimate"}.get(exc.name, exc.name)
        raise cli.CliError(f"{opt}: {str(exc).split(': ', 1)[1]}") from None
    n = robot.n
    cli._check_memory(8.0 * ex.samples * (5 * n + 10 * n * n),
                      f"--data {args.data} ({ex.samples} samples of {n} joints)",
                      "use fewer samples")
    bp = base_parameters(robot)
    try:
        res = identify(robot, ex.q, ex.qd, ex.qdd, ex.tau, method=args.method, base=bp)
    except kd.ArgumentError as exc:
        if exc.name in ("q", "tau"):
            raise cli.CliError(f"--data {args.data}: {exc} (here {ex.samples} samples for "
                               f"{bp.rank} base parameters)") from None
        raise
    pre = ex.preprocessing
    data = {"robot": robot.name, "method": res.method, "data": args.data,
            "samples": ex.samples, "columns": {k: list(v) for k, v in ex.columns.items()},
            "preprocessing": None if pre is None else {
                "filter": pre.filter, "order": pre.order, "cutoff": pre.cutoff,
                "rate": pre.rate, "derivative": pre.derivative,
                "tau_filtered": pre.tau_filtered, "dropped_each_end": pre.dropped,
                "decimation": pre.decimation, "samples_read": pre.samples_read},
            "cond": res.cond, "success": bool(res.success), "message": res.message,
            "sigma": res.sigma.tolist(),
            "base_parameters": [{"name": n_, "estimate": float(b), "std": float(s)}
                                for n_, b, s in zip(bp.names, res.theta_base, res.std)]}
    lines = [f"{robot.name}: identification from {args.data}, {ex.samples} samples",
             ("q, qd, qdd and tau as given" if pre is None else f"preprocessing: {pre}"),
             f"{bp.rank} base parameters of {bp.size}; method {res.method}: {res.message}",
             res.table(), f"noise estimated per joint [N m or N]: {cli._fmt(res.sigma, 4)}"]
    _physical(res, robot, data, lines)
    _write_out(args, res, robot, pre, args.data, data, lines)
    cli._emit(args, data, "\n".join(lines))
    if not res.success:
        raise SystemExit(1)


def _physical(res, robot, data: dict, lines: list) -> None:
    """A physical fit's full theta and its consistency, into the JSON and the text."""
    from kinedyn.identification.physical import pseudo_inertia_eigenvalues

    if res.theta is None:
        return
    eig = pseudo_inertia_eigenvalues(res.theta, robot.n)
    data["theta"] = res.theta.tolist()
    data["min_pseudo_inertia_eigenvalue"] = float(eig.min())
    lines.append(f"physically consistent: smallest pseudo-inertia eigenvalue "
                 f"{eig.min():.3g} (every link's LMI holds)")
