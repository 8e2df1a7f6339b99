"""The command line of tools/plot.py: one subcommand per figure. Bad input ends with a
message naming the file and the field, exit status 1; a bad command line with argparse's
usage message, exit status 2."""

import argparse
import sys

from .common import InputError


def parser():
    p = argparse.ArgumentParser(
        prog="plot.py", description="Pictures of cac runs as PNG (docs/pictures.md).")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    c = sub.add_parser("curves", help="training curves of both stages (Fig. 5 shape)",
                       description="Safe rate and returns over environment steps, stage 1 "
                       "then stage 2, from metrics CSV files (train_cartpole --metrics, "
                       "cac.Agent.train(metrics=...)); several files draw side by side.")
    c.add_argument("csv", nargs="+", help="metrics CSV files")
    c.add_argument("--label", action="append", help="a label per CSV file, in order "
                   "(default: the file names)")
    c.add_argument("-o", "--out", default="training_curves.png", help="PNG to write")
    c.add_argument("--title")

    g = sub.add_parser("grid", help="certificate against Monte Carlo over cart-pole states "
                       "(Fig. 4)", description="Three panels on one colour scale from "
                       "certify_cartpole --grid-json.")
    g.add_argument("json", help="the --grid-json file")
    g.add_argument("-o", "--out", default="certificate_grid.png", help="PNG to write")
    g.add_argument("--title")

    a = sub.add_parser("auv", help="auv_pool episodes with the path coloured by V1 "
                       "(Fig. 6-7)", description="One panel per episode file of "
                       "tools/record_auv (or a bare cac_env_describe JSON).")
    a.add_argument("json", nargs="+", help="episode JSON files")
    a.add_argument("--beams-every", type=int, default=0, metavar="N",
                   help="draw the beams every N steps (default 0: at the start, the lowest "
                   "certificate and the end)")
    a.add_argument("--vmin", type=float, default=0.0, help="certificate at the lowest colour "
                   "(default 0; e.g. 0.8 to tell apart values near the threshold)")
    a.add_argument("-o", "--out", default="auv_episodes.png", help="PNG to write")
    a.add_argument("--title")

    q = sub.add_parser("q1", help="Q1 over the yaw-rate range in auv_pool situations "
                       "(Fig. 8)", description="Needs the cac package and libcac.so "
                       "(CAC_LIBRARY, or build/ of this checkout).")
    q.add_argument("agent", help="an auv_pool agent or certificate file, e.g. "
                   "models/auv_pool.cac")
    q.add_argument("--points", type=int, default=201, help="actions from -1 to 1 "
                   "(default 201)")
    q.add_argument("-o", "--out", default="q1_actions.png", help="PNG to write")
    q.add_argument("--title")
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        if args.command == "curves":
            from . import curves
            curves.plot(args.csv, args.out, args.label, args.title)
        elif args.command == "grid":
            from . import grid
            grid.plot(args.json, args.out, args.title)
        elif args.command == "auv":
            from . import auv
            if args.beams_every < 0:
                raise InputError("--beams-every must be 0 or more")
            auv.plot(args.json, args.out, args.beams_every, args.title, args.vmin)
        else:
            from . import q1
            q1.plot(args.agent, args.out, args.points, args.title)
    except InputError as e:
        print("plot.py %s: error: %s" % (args.command, e), file=sys.stderr)
        return 1
    return 0
