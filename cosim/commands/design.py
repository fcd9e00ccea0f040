"""``cosim design``: the controller design of sections 3-4, as a report or JSON."""

from __future__ import annotations

import argparse
import json

from cosim.design_report import design_summary, format_report
from cosim.designs import add_design_options, design_from_args


def add_parser(sub: argparse._SubParsersAction, name: str) -> None:
    """Register ``cosim design``."""
    p = sub.add_parser(name, help="design the preview and linear controllers; compare with the paper",
                       description="Design the optimal preview controller (eqs. 7-13), its Kalman "
                       "estimator (eqs. 14-16) and the linear controller D(z) (eqs. 20-22).")
    add_design_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the report")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the design."""
    pair = design_from_args(args)
    if args.json:
        print(json.dumps(design_summary(pair), indent=2))
    else:
        print(format_report(pair))
    return 0
