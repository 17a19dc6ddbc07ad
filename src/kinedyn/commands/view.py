"""``kinedyn view``: the arm in the browser (joint sliders), or as one self-contained HTML file."""
from __future__ import annotations

import os


def register(sub, model_arg) -> None:
    s = sub.add_parser("view", help="the arm in a 3-D viewer in the browser (joint sliders), "
                       "or written as one HTML file that opens offline (--html)")
    model_arg(s)
    s.add_argument("--q", type=float, nargs="+", help="joint positions [rad or m] (default 0)")
    s.add_argument("--deg", action="store_true", help="--q of revolute joints in degrees")
    s.add_argument("--html", metavar="FILE",
                   help="write one self-contained HTML page (no network needed to open it) "
                   "instead of starting the viewer")
    s.add_argument("--meshes", choices=("visual", "collision", "none"), default="visual",
                   help="a URDF's visual (default) or collision meshes, or none: joint and "
                   "link primitives")
    s.add_argument("--urdf", metavar="FILE",
                   help="draw the meshes of this URDF (default: MODEL's own file)")
    s.add_argument("--no-frames", action="store_true", help="do not draw the link frames")
    s.add_argument("--no-com", action="store_true", help="do not draw the centres of mass")
    s.add_argument("--host", default="127.0.0.1", help="viewer's address (default 127.0.0.1)")
    s.add_argument("--port", type=int, default=8080, help="viewer's port (default 8080, or "
                   "the next free one)")
    s.set_defaults(fn=run)


def html_path(path: str, option: str) -> str:
    """``path`` when an HTML page can be written there; else a CliError (said before the
    work is done)."""
    from kinedyn import cli

    if not path.lower().endswith((".html", ".htm")):
        raise cli.CliError(f"{option} writes an .html file, given {path!r}")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise cli.CliError(f"{option} {path!r}: no such directory {folder!r}")
    if os.path.isdir(path):
        raise cli.CliError(f"{option} {path!r} is a directory; give a file name")
    return path


def need_extra() -> None:
    """A CliError naming the extra to install when viser or trimesh is missing."""
    from kinedyn import cli
    from kinedyn.view import _deps

    try:
        _deps.viser()
        _deps.trimesh()
    except ImportError as exc:
        raise cli.CliError(str(exc)) from None


def run(args) -> None:
    import kinedyn as kd
    from kinedyn import cli

    if args.html:
        html_path(args.html, "--html")
    need_extra()
    robot = cli._robot_of(args)
    q = cli._to_si(robot, cli._vector(args.q, robot.n, "--q"), args.deg)
    scene = kd.view.scene(robot, q, urdf=args.urdf,
                          meshes=None if args.meshes == "none" else args.meshes,
                          frames=not args.no_frames, com=not args.no_com)
    for problem in scene.problems:
        cli._warn(problem)
    p = kd.fk(robot, q)[:3, 3]
    data = {"robot": robot.name, "q": q.tolist(), "tool_position": p.tolist(),
            "meshes": scene.meshes, "shapes": len(scene.visuals),
            "problems": list(scene.problems)}
    if args.html:
        page = scene.to_html(args.html)
        data.update(html=args.html, bytes=len(page.encode("utf-8")))
        cli._emit(args, data, f"{scene.message}\n{robot.name} at q = {cli._fmt(q, 4)} (tool at "
                  f"{cli._fmt(p, 4)} m) written to {args.html} "
                  f"({data['bytes'] / 1e6:.1f} MB, opens offline)")
        return
    import time

    viewer = scene.show(host=args.host, port=args.port)
    data["url"] = viewer.url
    cli._emit(args, data, f"{scene.message}\nviewer at {viewer.url} (joint sliders in its "
              "panel); Ctrl-C stops it")
    try:
        while True:
            time.sleep(1.0)
    finally:  # Ctrl-C: the CLI's handler returns 130 after the server is stopped
        viewer.close()
