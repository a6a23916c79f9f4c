"""The argument parser of ``pantodyn``: every command's options.

Holds `build_parser` and the helpers that add the options several commands share
(the model's config and ``--set``, and the run options). It knows the commands by
name only; `pantodyn.cli.COMMANDS` maps each name to its function.
"""

from __future__ import annotations

import argparse
import typing

from ..config.schema import Simulation
from ..version import __version__


def _add_model_args(p: argparse.ArgumentParser, json_flag: bool = True) -> None:
    p.add_argument("config", help="preset name (see 'pantodyn presets') or path to a TOML file")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a config value (repeatable), e.g. --set line.spans=5",
    )
    if json_flag:
        p.add_argument("--json", action="store_true", help="print machine-readable JSON")


class _Parser(argparse.ArgumentParser):
    """argparse's parser with its usage errors on one line (the option, the value, and where
    the allowed ones are listed), exit code 2 as before."""

    def error(self, message: str):
        line = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {line} (allowed: see '{self.prog} --help')\n")

    def parse_args(self, args=None, namespace=None):
        # arguments no command knows are reported by that command (its --help lists them)
        parsed, extra = self.parse_known_args(args, namespace)
        if extra:
            command = self.commands.get(getattr(parsed, "command", None), self)
            command.error(f"unrecognized arguments: {' '.join(extra)}")
        return parsed


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="pantodyn",
        description="Pantograph-catenary dynamic interaction: catenary model, statics, modes.",
    )
    parser.add_argument("--version", action="version", version=f"pantodyn {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    parser.commands = sub.choices  # name -> the command's parser

    p = sub.add_parser("presets", help="list the built-in models with their source")
    p.add_argument("--json", action="store_true", help="print machine-readable JSON")

    p = sub.add_parser("show", help="print the full resolved config as TOML (units in comments)")
    _add_model_args(p, json_flag=False)

    p = sub.add_parser("statics", help="dropper lengths and tensions, heights, messenger sag")
    _add_model_args(p)
    p.add_argument("--plot", metavar="FILE.png", help="draw both wires and the droppers")

    p = sub.add_parser("modes", help="natural frequencies of the line about its static state")
    _add_model_args(p)
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "--max-freq",
        type=float,
        metavar="HZ",
        help="all modes below this frequency [Hz] (default 20)",
    )
    group.add_argument("--n-modes", type=int, metavar="N", help="the lowest N modes")
    p.add_argument("--plot", metavar="FILE.png", help="draw the first mode shapes")
    p.add_argument(
        "--plot-count",
        type=int,
        default=4,
        metavar="N",
        help="how many mode shapes --plot draws (default 4)",
    )
    p = sub.add_parser("run", help="run a pantograph along the line; statistics, result.nc, plots")
    _add_model_args(p)
    _add_run_args(p)
    p.add_argument(
        "-o",
        "--out",
        default="out",
        metavar="DIR",
        help="folder for result.nc and the plots (default: out)",
    )
    p.add_argument("--no-plots", action="store_true", help="write result.nc only")

    p = sub.add_parser("validate", help="EN 50318:2002 check at 250 and 300 km/h (PASS/FAIL)")
    _add_model_args(p)
    _add_run_args(p, speed=False)
    p.add_argument(
        "--speeds",
        default="250,300",
        metavar="KMH,KMH",
        help="speeds to check, from the standard's table (default: 250,300)",
    )
    p.add_argument("-o", "--out", metavar="DIR", help="also write each run's result.nc here")

    p = sub.add_parser(
        "check", help="check a model and its run settings without building anything (fast)"
    )
    _add_model_args(p)
    _add_run_args(p)

    p = sub.add_parser(
        "frame", help="pantograph frame: head path and friction transfer coefficient A/M"
    )
    _add_model_args(p)
    p.add_argument(
        "--theta",
        metavar="DEG|START:STOP:COUNT",
        help="rising angle(s) [deg]: one value or start:stop:count, e.g. 10:50:41 "
        "(default: pantograph.frame.rising_angle_deg)",
    )
    p.add_argument("--plot", metavar="FILE.png", help="draw A/M against the angle and the linkage")

    p = sub.add_parser("plot", help="redraw the figures from a results file")
    p.add_argument("result", help="a result.nc written by 'pantodyn run'")
    p.add_argument("-o", "--out", metavar="DIR", help="folder for the plots (default: beside it)")

    p = sub.add_parser(
        "sweep", help="run a grid of cases on Dask, resumably; results table and plots"
    )
    _add_model_args(p)
    p.add_argument(
        "--param",
        dest="params",
        action="append",
        required=True,
        metavar="KEY=SPEC",
        help="a swept value (repeatable): KEY a dotted config key (or speed_kmh), SPEC "
        "start:stop:count (inclusive) or a comma list, e.g. --param friction.mu=0.1:0.8:8",
    )
    p.add_argument(
        "--zip",
        action="store_true",
        help="take the lists side by side (equal lengths), not every combination",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on an existing Dask cluster, e.g. tcp://host:8786 (its workers must see DIR)",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="processes of the local cluster (default: all cores)",
    )
    p.add_argument(
        "-o", "--out", default="sweep", metavar="DIR", help="folder of the sweep (default: sweep)"
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="run again the cases that failed before (finished ones are always skipped)",
    )
    p.add_argument("--no-plots", action="store_true", help="write the tables only")
    _add_run_args(p, speed=False)

    p = sub.add_parser(
        "assess",
        help="EN 50367 / TSI Energy assessment over a range of speeds; assessment.json, report",
    )
    _add_model_args(p)
    p.add_argument(
        "--speeds",
        required=True,
        metavar="SPEC",
        help="speeds [km/h]: start:stop:count (inclusive) or a comma list, as sweep --param, "
        "e.g. 200:320:7 or 250,300",
    )
    p.add_argument(
        "--limits",
        metavar="FILE.toml",
        help="limits file replacing the built-in EN 50367 / TSI Energy one (docs/assessment.md)",
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster")
    p.add_argument("--workers", type=int, metavar="N", help="local cluster size (all cores)")
    p.add_argument("-o", "--out", default="assess", metavar="DIR", help="folder (default: assess)")
    p.add_argument(
        "--retry-failed", action="store_true", help="run again the speeds that failed before"
    )
    _add_run_args(p, speed=False)

    p = sub.add_parser("study", help="a published study end to end, e.g. chen2017-friction")
    p.add_argument("name", help="the study: chen2017-friction (the seed's Section 5)")
    p.add_argument(
        "--config", default="chen2017", help="base model (preset or TOML; default: chen2017)"
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a config value in every case (repeatable), e.g. --set line.spans=7",
    )
    p.add_argument("--mu", metavar="SPEC", help="mu sweep: start:stop:count or a list (0.1:0.8:8)")
    p.add_argument(
        "--theta", metavar="SPEC", help="rising-angle sweep [deg]: start:stop:count (10:50:9)"
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster")
    p.add_argument("--workers", type=int, metavar="N", help="local cluster size (all cores)")
    p.add_argument("-o", "--out", default="study", metavar="DIR", help="folder (default: study)")
    p.add_argument("--json", action="store_true", help="print the cases as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def _add_run_args(p: argparse.ArgumentParser, speed: bool = True) -> None:
    if speed:
        p.add_argument(
            "--speed",
            type=float,
            metavar="KMH",
            help="running speed [km/h] (default: simulation.speed_kmh)",
        )
    p.add_argument(
        "--solver",
        choices=typing.get_args(Simulation.model_fields["solver"].annotation),
        help="time integrator (default: simulation.solver)",
    )
    p.add_argument(
        "--contact", choices=["compatibility", "penalty"], help="contact law (default: contact.law)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
