"""Command line: python -m pytdek {run,analyse,compare,survey,survey-report,prepare-star} ..."""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    from .survey.execute import die_with_parent
    die_with_parent()
    parser = argparse.ArgumentParser(prog="python -m pytdek", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p_run = sub.add_parser("run", help="run the pipeline a namelist describes")
    p_run.add_argument("namelist")
    p_run.add_argument("--set", action="append", default=[], metavar="GROUP.KEY=VALUE",
                       help="override a namelist value (repeatable)")
    p_star = sub.add_parser("prepare-star", help="find or relax the cached star a tde namelist needs")
    p_star.add_argument("namelist")
    p_star.add_argument("--set", action="append", default=[], metavar="GROUP.KEY=VALUE")
    p_sv = sub.add_parser("survey", help="run a survey of runs described by a TOML file")
    p_sv.add_argument("file")
    p_sv.add_argument("--scheduler", metavar="ADDRESS",
                      help="use a running Dask scheduler instead of a local cluster")
    p_sv.add_argument("--job-script", action="store_true",
                      help="print the batch job script of the [cluster] section and exit")
    p_sv.add_argument("--collect", action="store_true",
                      help="run nothing: write survey.csv and the plots from the runs on disk "
                           "(a survey in progress, or stopped)")
    p_rep = sub.add_parser("survey-report", help="redraw survey.csv and plots from a survey's directory")
    p_rep.add_argument("output_dir")
    p_an = sub.add_parser("analyse", help="summary.json and plots for a tde output directory")
    p_an.add_argument("output_dir")
    p_an.add_argument("--format", default="png", choices=["png", "pdf", "svg"],
                      help="file format of the plots (default png)")
    p_cmp = sub.add_parser("compare", help="overlay several runs in one figure")
    p_cmp.add_argument("output_dirs", nargs="+")
    p_cmp.add_argument("--out", default=None,
                       help="output file (default: FIRST_DIR/compare.FORMAT)")
    p_cmp.add_argument("--labels", nargs="+", default=None, metavar="LABEL",
                       help="one legend label per run, in order")
    p_cmp.add_argument("--format", default=None, choices=["png", "pdf", "svg"],
                       help="file format (default png, or the suffix of --out)")
    p_tp = sub.add_parser("make-geodesic-demo", help="write a test-particle file for inputs/geodesic_demo.nml")
    p_tp.add_argument("path")
    p_tp.add_argument("--spin", type=float, default=0.9)
    p_tp.add_argument("--coords", default="KS", choices=["KS", "BL"])
    args = parser.parse_args(argv)
    if args.command == "make-geodesic-demo":
        from .testparticles import geodesic_demo
        geodesic_demo(args.path, args.spin, args.coords)
        print(f"wrote {args.path}")
        return 0
    if args.command == "run":
        from .pipeline import run
        return run(args.namelist, args.set)
    if args.command == "prepare-star":
        from .pipeline import prepare_star
        return prepare_star(args.namelist, args.set)
    if args.command == "survey":
        from .survey import cli
        return cli.survey(args.file, scheduler=args.scheduler, job_script=args.job_script, collect=args.collect)
    if args.command == "survey-report":
        from .survey import cli
        return cli.report_command(args.output_dir)
    from . import analysis_cli
    if args.command == "analyse":
        return analysis_cli.analyse(args.output_dir, fmt=args.format)
    return analysis_cli.compare(args.output_dirs, args.out, labels=args.labels, fmt=args.format)


if __name__ == "__main__":
    sys.exit(main())
