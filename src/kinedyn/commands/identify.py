"""``kinedyn identify MODEL [--noise SIGMA] [--duration T] [--method ols|wls|physical]
[--seed S] [--json]``: a simulated identification experiment on a robot.

The robot follows an optimised Fourier excitation; its torques come from ``kd.rnea`` plus
Gaussian noise; the base parameters are estimated and compared with the true ones.
"""
from __future__ import annotations

import sys

METHODS = ("ols", "wls", "physical")


def register(sub, model_arg) -> None:
    s = sub.add_parser("identify", help="simulated identification experiment: excitation, "
                       "noisy torques, estimate of the base parameters against the truth")
    model_arg(s)
    s.add_argument("--noise", type=float, default=0.1,
                   help="standard deviation of the torque noise [N m or N] (default 0.1)")
    s.add_argument("--duration", type=float, default=20.0,
                   help="length of the experiment [s] (default 20)")
    s.add_argument("--rate", type=float, default=100.0, help="sampling rate [Hz] (default 100)")
    s.add_argument("--period", type=float, default=10.0,
                   help="period of the Fourier excitation [s] (default 10)")
    s.add_argument("--harmonics", type=int, default=5, help="harmonics per joint (default 5)")
    s.add_argument("--iterations", type=int, default=15,
                   help="optimiser iterations for the excitation (default 15; 0: random)")
    s.add_argument("--method", choices=METHODS, default="ols",
                   help="ordinary, weighted or physically consistent least squares")
    s.add_argument("--seed", type=int, default=0, help="seed of excitation and noise")
    s.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    s.set_defaults(fn=run)


def run(args) -> None:
    import numpy as np

    import kinedyn as kd
    from kinedyn import cli
    from kinedyn.identification import base_parameters, fourier_excitation, identify
    from kinedyn.identification.physical import pseudo_inertia_eigenvalues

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
    if res.theta is not None:
        eig = pseudo_inertia_eigenvalues(res.theta, robot.n)
        data["theta"] = res.theta.tolist()
        data["min_pseudo_inertia_eigenvalue"] = float(eig.min())
        lines.append(f"physically consistent: smallest pseudo-inertia eigenvalue "
                     f"{eig.min():.3g} (every link's LMI holds)")
    cli._emit(args, data, "\n".join(lines))
    if not res.success:
        raise SystemExit(1)
