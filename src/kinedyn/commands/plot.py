"""``kinedyn plot``: draw the arm at a configuration (or its workspace) to a file."""
from __future__ import annotations


def register(sub, model_arg) -> None:
    s = sub.add_parser("plot", help="draw the arm at q (or its workspace) to an image file")
    model_arg(s)
    s.add_argument("--q", type=float, nargs="+", help="joint positions [rad or m] (default 0)")
    s.add_argument("--out", required=True, metavar="FILE",
                   help="image file to write; its extension names the format (.png, .pdf, "
                   ".svg, .jpg, ...: those matplotlib writes)")
    s.add_argument("--frames", action="store_true", help="draw the link frames")
    s.add_argument("--workspace", action="store_true",
                   help="draw the workspace under the arm (a planar arm's reachable "
                        "area; a spatial arm's as a 3-D point cloud)")
    s.set_defaults(fn=run)


def run(args) -> None:
    import kinedyn as kd
    from kinedyn import cli

    cli._figure_path(args.out, "--out")
    robot = cli._robot_of(args)
    q = cli._vector(args.q, robot.n, "--q")
    try:
        from kinedyn import plot
        if args.workspace:
            fig = plot.workspace(robot)
            plot.arm(robot, q, ax=fig.axes[0], frames=args.frames or None, color="C3")
        else:
            fig = plot.arm(robot, q, frames=args.frames or None)
    except ImportError as exc:
        raise cli.CliError(str(exc)) from None
    cli._save_figure(fig, args.out, "--out")
    p = kd.fk(robot, q)[:3, 3]
    data = {"robot": robot.name, "q": q.tolist(), "tool_position": p.tolist(), "out": args.out}
    cli._emit(args, data, f"{robot.name} at q = {cli._fmt(q, 4)} (tool at {cli._fmt(p, 4)} m) "
              f"drawn to {args.out}")
