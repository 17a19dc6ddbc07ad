"""``kinedyn simulate``: run a built-in controller to a set point and report its Lyapunov
function along the run (compiled RK4 at a sample rate), with an optional figure or animation."""
from __future__ import annotations

import os
import time

import numpy as np

CONTROLLERS = ("pd-gravity", "pd", "computed-torque", "pd-plus", "cartesian-pd",
               "operational-space", "impedance")
# the task-space laws: to the tool's pose at --to (position only on arms of fewer than 6 joints)
TASK = ("cartesian-pd", "operational-space", "impedance")
TRACKING = ("computed-torque", "pd-plus")  # the laws that follow a reference
PROFILES = ("quintic", "cubic", "lspb")  # --track: kinedyn.trajectory's rest-to-rest profiles


def register(sub, model_arg) -> None:
    s = sub.add_parser("simulate", help="simulate a controller to a set point; V(t) along the run",
                       description="Simulate MODEL from --from (default 0, at rest) under a "
                       "built-in controller to the set point --to, with compiled RK4 at --rate "
                       "Hz, and report the error and the Lyapunov function V along the run. "
                       "Default gains place each joint's poles near -OMEGA (Kp = w^2, Kd = 2 w, "
                       "times the mass matrix diagonal at --to except for computed torque).")
    model_arg(s)
    s.add_argument("--controller", choices=CONTROLLERS,
                   help="the control law (default pd-gravity; computed-torque with --track); "
                   "cartesian-pd, operational-space and impedance regulate the tool to its "
                   "pose at --to (kinedyn.control.task_space; Kp = w^2, Kd = 2 w per unit "
                   "task inertia)")
    s.add_argument("--to", type=float, nargs="+", required=True, metavar="Q",
                   help="set point [rad or m], one value per joint")
    s.add_argument("--from", dest="start", type=float, nargs="+", metavar="Q",
                   help="initial configuration (default 0)")
    s.add_argument("--duration", type=float, default=3.0, help="simulated time [s] (default 3)")
    s.add_argument("--track", choices=PROFILES,
                   help="track a rest-to-rest reference of this profile from --from to --to "
                   "lasting --duration (computed-torque or pd-plus; without it those laws "
                   "follow a minimum-jerk path over the first half of the run)")
    s.add_argument("--payload", type=float, nargs="+", metavar=("MASS", "COM"),
                   help="a point payload of MASS [kg] fixed to the end effector, at COM x y z "
                   "[m] in its frame (default 0 0 0); the model the controller uses "
                   "carries it too (Robot.with_payload)")
    s.add_argument("--rate", type=float, default=1000.0,
                   help="integration rate [Hz] (default 1000)")
    s.add_argument("--omega", type=float, default=8.0,
                   help="closed-loop bandwidth of the default gains [rad/s] (default 8)")
    s.add_argument("--kp", type=float, nargs="+", help="Kp: one value, or one per joint")
    s.add_argument("--kd", type=float, nargs="+", help="Kd: one value, or one per joint")
    s.add_argument("--joint-limits", choices=("ignore", "stop", "clamp"), default="ignore",
                   help="the model's joint limits: ignore them (default), stop the run when "
                   "a joint leaves them, or clamp (hard inelastic stops)")
    s.add_argument("--codegen", action="store_true",
                   help="run on code generated for this robot and law (2-4x faster steps; "
                   "compiled once per robot and cached, about 10 s the first time); "
                   "without it, generated code runs where it is compiled already or the "
                   "run is long enough to pay for it")
    s.add_argument("--plot", metavar="FILE",
                   help="write a figure (q, tau, V) to FILE; its extension names the format "
                   "(.png, .pdf, .svg, ...)")
    s.add_argument("--animate", metavar="FILE", help="write an animation (.gif or .html)")
    s.add_argument("--html", metavar="FILE",
                   help="write the run as one self-contained 3-D HTML page (kinedyn.view: "
                   "the arm's meshes, the tool path, a time slider; opens offline)")
    s.add_argument("--csv", metavar="FILE",
                   help="write the run to FILE as CSV: t, q1..qn, qd1.., qdd1.., tau1.., "
                   "q_ref1.. (the reference), energy, V, Vdot, one line per sample "
                   "(SimulationResult.to_csv)")
    s.add_argument("--frames", type=int, default=60,
                   help="frames of the animation (default 60)")
    s.set_defaults(fn=run)


def _gain(values, default, n, name):
    from kinedyn import cli

    if values is None:
        return default
    if len(values) == 1:
        return np.full(n, values[0])
    return cli._vector(values, n, name)


def run(args) -> None:
    import kinedyn as kd
    from kinedyn import cli
    from kinedyn import trajectory as tj
    from kinedyn.control import (PD, CartesianPD, ComputedTorque, Impedance, OperationalSpace,
                                 PDGravity, PDPlus, simulate)

    robot = cli._robot_of(args)
    payload = None
    if args.payload is not None:
        if len(args.payload) not in (1, 4):
            raise cli.CliError(f"--payload takes MASS or MASS x y z, given {len(args.payload)} "
                               "values")
        mass, com = args.payload[0], (args.payload[1:] or [0.0, 0.0, 0.0])
        try:
            robot = robot.with_payload(mass, com)
        except kd.ModelError as exc:
            raise cli.CliError(f"--payload {' '.join(f'{v:g}' for v in args.payload)}: "
                               f"{exc}") from None
        payload = {"mass": mass, "com": list(com)}
    controller = args.controller or ("computed-torque" if args.track else "pd-gravity")
    if args.track and controller not in TRACKING:
        raise cli.CliError(f"--track needs a controller that tracks a reference (--controller "
                           f"{' or '.join(TRACKING)}); {controller} regulates to --to")
    n = robot.n
    goal = cli._vector(args.to, n, "--to")
    q0 = cli._vector(args.start, n, "--from")
    for name, v in (("--duration", args.duration), ("--rate", args.rate),
                    ("--omega", args.omega)):
        if not (np.isfinite(v) and v > 0):
            raise cli.CliError(f"{name} must be a positive number, given {v}")
    if args.frames < 2:
        raise cli.CliError(f"--frames must be at least 2, given {args.frames}")
    steps = float(np.round(args.duration * args.rate))  # a float: it may be inf
    if steps < 2:
        raise cli.CliError(f"--duration {args.duration} s at --rate {args.rate} Hz is fewer than "
                           "2 steps")
    # t, E, V, Vdot and q, qd, qdd, tau at each of the steps + 1 output times [8 bytes each].
    cli._check_memory(8.0 * (steps + 1) * (4 + 4 * n),
                      f"--duration {args.duration:g} s at --rate {args.rate:g} Hz "
                      f"({steps + 1:.3g} samples of {n} joints)",
                      "shorten the run or lower the rate")
    steps = int(steps)
    # The output files are checked before the run, not after it.
    if args.plot:
        cli._figure_path(args.plot, "--plot")
    if args.animate and not args.animate.lower().endswith((".gif", ".html", ".htm")):
        raise cli.CliError(f"--animate writes .gif or .html files, given {args.animate!r}")
    if args.html:  # the view extra's page: checked here, written after the run
        from kinedyn.commands import view as view_cmd
        view_cmd.html_path(args.html, "--html")
        view_cmd.need_extra()
    if args.csv:
        folder = os.path.dirname(os.path.abspath(args.csv))
        if not os.path.isdir(folder):
            raise cli.CliError(f"--csv {args.csv!r}: no such directory {folder!r}")
        if os.path.isdir(args.csv):
            raise cli.CliError(f"--csv {args.csv!r} is a directory; give a file name")
    w = args.omega
    # Computed torque's gains act on accelerations (the loop is linearised); the others'
    # act on torques, so each joint's are scaled by its inertia to put its poles near -w.
    if controller not in TASK:  # (the task laws' gains are per task row: _task_controller)
        m = np.ones(n) if controller == "computed-torque" else \
            np.diag(kd.mass_matrix(robot, goal))
        Kp = _gain(args.kp, m * w**2, n, "--kp")
        Kd = _gain(args.kd, 2 * m * w, n, "--kd")
    ref = None
    if controller in TASK:
        ctl = _task_controller(kd, cli, robot, controller, goal, w, args, CartesianPD,
                               OperationalSpace, Impedance)
    elif controller == "pd-gravity":
        ctl = PDGravity(robot, Kp, Kd, goal)
    elif controller == "pd":
        ctl = PD(robot, Kp, Kd, goal)
    else:
        # --track's profile over the run; else a minimum-jerk path over its first half
        # (the arm then settles at the set point).
        ref = getattr(tj, args.track)(q0, goal, args.duration) if args.track else \
            tj.minimum_jerk(q0, goal, args.duration / 2)
        ctl = (ComputedTorque if controller == "computed-torque" else PDPlus)(robot, Kp, Kd,
                                                                             ref)
    t = np.linspace(0.0, args.duration, steps + 1)
    t0 = time.perf_counter()
    try:
        res = simulate(robot, q0, np.zeros(n), t, ctl, method="rk4", progress=not args.json,
                       joint_limits=args.joint_limits,
                       codegen=True if args.codegen else "auto")
    except kd.ArgumentError as exc:
        if exc.name == "t":  # the library's t is the user's --duration and --rate
            raise cli.CliError(f"{exc} (here: --duration {args.duration:g} s at --rate "
                               f"{args.rate:g} Hz, {steps + 1} samples)") from None
        raise
    elapsed = time.perf_counter() - t0
    good = np.flatnonzero(np.isfinite(res.V))
    rise = float(np.max(np.diff(res.V[good]))) if good.size > 1 else float("nan")
    qf = res.q[good[-1]]
    err = goal - qf
    data = {"robot": robot.name, "controller": controller, "success": bool(res.success),
            "message": res.message, "duration": args.duration, "rate": args.rate,
            "Kp": ctl.Kp.diagonal().tolist(), "Kd": ctl.Kd.diagonal().tolist(),
            "q_final": qf.tolist(), "error": err.tolist(), "error_norm": float(np.linalg.norm(err)),
            "V_start": float(res.V[0]), "V_end": float(res.V[good[-1]]),
            "V_max_increase": rise, "energy_end": float(res.energy[good[-1]]),
            "seconds": elapsed, "codegen": bool(args.codegen)}
    verdict = "non-increasing" if rise <= 1e-9 * max(1.0, res.V[0]) else "INCREASED"
    lines = [f"{robot.name}: {controller} from {cli._fmt(q0, 4)} to {cli._fmt(goal, 4)}, "
             f"{args.duration:g} s at {args.rate:g} Hz (compiled RK4"
             f"{', code generated for this robot' if args.codegen else ''}, {elapsed:.2f} s "
             "wall; the first run compiles)",
             f"  Kp = {cli._fmt(ctl.Kp.diagonal(), 4)}, Kd = {cli._fmt(ctl.Kd.diagonal(), 4)}",
             f"  {res.message}",
             f"  final q      = {cli._fmt(qf)}",
             f"  error q* - q = {cli._fmt(err)}  (norm {np.linalg.norm(err):.3g})",
             f"  V: {res.V[0]:.6g} -> {res.V[good[-1]]:.6g}; largest step-to-step increase "
             f"{rise:.3g} ({verdict})"]
    if res.task is not None:
        pe = res.task.position_error[good[-1]]
        data["task_position_error_end"] = float(pe)
        data["task"] = res.task.message
        lines.append(f"  tool ({ctl.axes}): position error at the end {pe:.3g} m; "
                     f"{res.task.message}")
    if payload is not None:
        data["payload"] = payload
        lines.insert(1, f"  payload {payload['mass']:g} kg at {cli._fmt(payload['com'], 4)} m "
                     f"in the {robot.tip_name!r} frame")
    if args.track:
        track_err = np.linalg.norm(ref.q(res.t[good]) - res.q[good], axis=-1)
        data["track"] = args.track
        data["tracking_error_max"] = float(np.max(track_err))
        data["tracking_error_end"] = float(track_err[-1])
        lines.append(f"  tracking a {args.track} profile over {args.duration:g} s: largest "
                     f"error |q_ref - q| {np.max(track_err):.3g}, at the end "
                     f"{track_err[-1]:.3g}")
    if args.joint_limits == "clamp":
        hit = [robot.joints[i].name for i in range(n)
               if np.any(res.q[:, i] <= robot.lower[i]) or np.any(res.q[:, i] >= robot.upper[i])]
        data["joints_at_stops"] = hit
        if hit:
            lines.append(f"  hard stops held joint{'s' * (len(hit) > 1)} {', '.join(hit)}: "
                         "their impulses are outside the Lyapunov proof, so V may rise")
    if controller == "pd":
        pred = ctl.q_des - ctl.equilibrium
        data["predicted_error"] = pred.tolist()
        lines.append(f"  PD alone stops short: predicted error Kp^-1 g(q_bar) = {cli._fmt(pred)}")
    for path, what in ((args.plot, "figure"), (args.animate, "animation")):
        if not path:
            continue
        try:
            from kinedyn import plot
            if what == "figure":
                cli._save_figure(plot.summary(robot, res, title=f"{robot.name}, "
                                              f"{controller}"), path, "--plot")
            else:
                plot.animate(robot, res, path, max_frames=args.frames)
        except ImportError as exc:
            raise cli.CliError(str(exc)) from None
        data[what] = path
        lines.append(f"  {what} written to {path}")
    if args.html:
        page = kd.view.scene(robot, motion=res, path=True).to_html(args.html)
        data["html"] = args.html
        lines.append(f"  3-D page written to {args.html} ({len(page) / 1e6:.1f} MB)")
    if args.csv:
        res.to_csv(args.csv)
        data["csv"] = args.csv
        lines.append(f"  run written to {args.csv} ({res.t.size} samples)")
    cli._emit(args, data, "\n".join(lines))
    if not res.success:
        raise SystemExit(1)


def _task_controller(kd, cli, robot, controller, goal, w, args, CartesianPD, OperationalSpace,
                     Impedance):
    """The task-space law to the tool's pose at ``goal``, gains placing the task's poles
    near ``-w`` (Cartesian PD: times the task inertia's diagonal at ``goal``)."""
    axes = "pose" if robot.n >= 6 else "position"
    m = 6 if axes == "pose" else 3
    X = kd.fk(robot, goal)
    target = X if axes == "pose" else X[:3, 3]
    scale = np.ones(m)
    if controller == "cartesian-pd":
        J = kd.jacobian(robot, goal)[:m]
        A = J @ np.linalg.solve(kd.mass_matrix(robot, goal), J.T)
        scale = 1.0 / np.maximum(np.diag(A), 1e-12)  # an inertia per task row (no inverse of A)
    gains = []
    for flag, values, default in (("--kp", args.kp, scale * w**2),
                                  ("--kd", args.kd, scale * 2 * w)):
        if values is None:
            gains.append(default)
        elif len(values) in (1, m):
            gains.append(np.broadcast_to(np.asarray(values, dtype=float), (m,)))
        else:
            raise cli.CliError(f"{flag} takes one value or {m} (one per task row of the "
                               f"{axes}), given {len(values)}")
    Kp, Kd = gains
    try:
        if controller == "cartesian-pd":
            return CartesianPD(robot, Kp, Kd, target, axes=axes)
        if controller == "operational-space":
            return OperationalSpace(robot, Kp, Kd, target, axes=axes)
        return Impedance(robot, 1.0, Kd, Kp, target, axes=axes)  # unit mass: Kp, Kd per kg
    except kd.KinedynError as exc:
        raise cli.CliError(f"--controller {controller}: {exc}") from None
