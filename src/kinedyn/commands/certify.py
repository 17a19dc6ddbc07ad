"""``kinedyn certify MODEL [--samples N] [--seed S] [--sampled] [--domain limits|torus]
[--json]``: the certificate of the properties of SPEC.md section 4, with their constants
(estimates and rigorous bounds) and whether each is proved, sampled or unproved."""
from __future__ import annotations

import sys


def register(sub, model_arg) -> None:
    s = sub.add_parser("certify", help="certify the properties of M, C, g (SPEC.md section 4) "
                       "with their constants: estimates and rigorous bounds")
    model_arg(s)
    s.add_argument("--samples", type=int, default=None,
                   help="random configurations to sample (default 4096)")
    s.add_argument("--seed", type=int, default=None, help="seed of the samples (default: drawn "
                   "and printed)")
    s.add_argument("--boxes", type=int, default=None,
                   help="branch-and-bound budget of boxes per constant (default 15000)")
    s.add_argument("--sampled", action="store_true", help="estimates only, no rigorous bounds")
    s.add_argument("--domain", choices=("limits", "torus"), default=None,
                   help="suprema over the joint-limit box or the torus (default: the limit "
                   "box where every joint has finite limits, else the torus)")
    s.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    s.set_defaults(fn=run)


def run(args) -> None:
    from kinedyn import cli
    from kinedyn.properties.certify import DEFAULT_BOXES, DEFAULT_SAMPLES, certify

    samples = DEFAULT_SAMPLES if args.samples is None else args.samples
    boxes = DEFAULT_BOXES if args.boxes is None else args.boxes
    if samples < 16:
        raise cli.CliError(f"--samples must be at least 16, given {samples}")
    if boxes < 1:
        raise cli.CliError(f"--boxes must be at least 1, given {boxes}")
    if args.seed is not None and args.seed < 0:
        raise cli.CliError(f"--seed must be >= 0, given {args.seed}")
    robot = cli._robot_of(args)
    # q, qd, qdd and about twenty sampled quantities per sample [8 bytes each].
    cli._check_memory(8.0 * samples * (3 * robot.n + 20),
                      f"--samples {samples} of {robot.n} joints", "ask for fewer samples")
    progress = not args.no_progress and not args.json and sys.stderr.isatty()
    report = certify(robot, samples=samples, seed=args.seed, boxes=boxes,
                     method="sampled" if args.sampled else "auto", progress=progress,
                     domain=args.domain)
    cli._emit(args, report.to_dict(), str(report))
    # (exit 1 when a property is refuted or unchecked; "sampled" and "proved" both pass)
    if not report.holds:
        raise SystemExit(1)
