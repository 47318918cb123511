"""The ``oculomotor`` command line.

Every command is declared once, beside the code that runs it: a ``cmd_*`` function that runs it and,
right after it, a function decorated with :func:`command` that adds the command's arguments to its
subparser. :func:`build_parser` builds the parser from that registry and :func:`main` checks the
numeric options and the output locations, then dispatches; adding a command is one such pair.

Commands that write files write, by default, under ``./oculomotor-output/<name>/`` of the current
directory (:func:`default_output`), never into the package or its documentation; regenerating the
documentation's files passes ``--out docs/...`` explicitly.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence, Union

import numpy as np

# ------------------------------------------------------------------ the registry

OUTPUT_ROOT = "oculomotor-output"


def default_output(name: str, *parts: str) -> str:
    """The default output path of a command, ``oculomotor-output/NAME[/PARTS...]``, relative to the
    current directory: a run with the defaults writes into the user's folder, not into the package's docs."""
    return str(Path(OUTPUT_ROOT, name, *parts))


class CLIError(Exception):
    """A user error on the command line: printed as one line, exit status 2."""


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors (a bad value, a missing or unknown argument) are one line on
    stderr with exit status 2, like every other error of the command line, instead of the usage
    block; ``--help`` still prints the usage. Subparsers take the class of their parent."""

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {' '.join(message.split())} (see {self.prog} --help)\n")


# what a command writes: (attribute, "dir" | "file", flag) per output, or a function of the parsed
# arguments that returns (path, "dir" | "file", flag) per output (checked before the work starts)
Outputs = Union[Sequence[tuple[str, str, str]], Callable[[argparse.Namespace], list[tuple[str, str, str]]]]


@dataclass(frozen=True)
class Command:
    """One subcommand: its name ("reproduce"; "model info" inside a group), its one-line help, the
    function that runs it, the function that adds its arguments, and what it writes."""

    name: str
    help: str
    run: Callable[[argparse.Namespace], int]
    arguments: Callable[[argparse.ArgumentParser], None]
    outputs: Outputs = ()


COMMANDS: dict[str, Command] = {}  # in the order of ``oculomotor --help``
GROUPS: dict[str, tuple[str, str]] = {  # a group of subcommands: (help, dest of its subcommand's name)
    "model": ("inspect or export the plant model", "model_command"),
}


def command(name: str, run: Callable[[argparse.Namespace], int], *, help: str, outputs: Outputs = ()):
    """Register the decorated function, ``f(parser)``, as the one that adds the arguments of
    command ``name``, which ``run(args)`` runs."""
    def register(arguments: Callable[[argparse.ArgumentParser], None]):
        if name in COMMANDS:
            raise ValueError(f"command {name!r} is registered twice")
        COMMANDS[name] = Command(name, help, run, arguments, outputs if callable(outputs) else tuple(outputs))
        return arguments
    return register


def add_params(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", default=None, help="plant parameter TOML file (default: the packaged one)")


def add_variant(p: argparse.ArgumentParser) -> None:
    from oculomotor_env.params import DEFAULT_VARIANT, VARIANT_COMPARTMENTS, VARIANTS

    # the paper's checks read one GL and one OL per rectus: the compartment variant is the clinic's
    p.add_argument("--variant", choices=tuple(v for v in VARIANTS if not VARIANT_COMPARTMENTS[v]), default=DEFAULT_VARIANT,
                   help="plant variant: horizontal (LR and MR bilaminar, 8 innervations) or four_recti (all four "
                        "recti, 10) (default %(default)s)")


# ------------------------------------------------------------------ model info, model export


def _plant(args):
    from oculomotor_env.plant import Plant

    return Plant(args.params)


def _fmt_vec(v, digits=2):
    return "(" + ", ".join(f"{x:.{digits}f}" for x in v) + ")"


def cmd_model_info(args) -> int:
    import mujoco

    from oculomotor_env.model import STRANDS, SUSPENSIONS

    plant = _plant(args)
    m, pm = plant.model, plant.plant_model
    if args.markdown:
        print(params_markdown(plant.params))
        return 0
    if args.json:
        print(json.dumps(model_info_dict(plant), indent=2))
        return 0
    print(f"oculomotor plant (right eye) from {plant.params.origin}")
    n_tissue = m.nu - len(STRANDS)
    n_coupling = m.ntendon - len(STRANDS) - len(SUSPENSIONS)
    print(f"MuJoCo {mujoco.__version__}: nq={m.nq} nv={m.nv} nu={m.nu} ({len(STRANDS)} strands + {n_tissue} orbital-tissue) "
          f"na={m.na} ntendon={m.ntendon} ({len(STRANDS)} strands + {len(SUSPENSIONS)} suspensions + {n_coupling} layer "
          f"couplings), timestep={m.opt.timestep * 1e3:g} ms")
    print("\nFrame: x anterior, y subject's left (medial), z up; origin globe centre. "
          "Gaze angles: abduction, elevation, extorsion > 0 (deg).")
    arms = plant.moment_arms_mm()
    print("\nStrands at primary position (zero innervation)")
    print(f"{'strand':7s} {'F0 gf':>7s} {'L0 mm':>7s} {'slack mm':>8s} {'vmax L0/s':>9s} {'length mm':>9s} "
          f"{'L/L0':>5s}  moment arm x,y,z mm (torque per tension)")
    for i, s in enumerate(pm.strands):
        print(f"{s.name:7s} {s.max_force / 9.80665e-3:7.1f} {s.optimal_length * 1e3:7.2f} {s.tendon_slack * 1e3:8.2f} "
              f"{s.vmax:9.2f} {plant.strand_length_mm[i]:9.2f} {plant.normalized_fiber_length[i]:5.2f}  {_fmt_vec(arms[i])}")
    print("\nSuspensions (linear, pull only)")
    print(f"{'suspension':32s} {'k gf/mm':>8s} {'rest mm':>8s} {'force gf':>8s}")
    for s, f in zip(pm.suspensions, plant.suspension_force_g):
        print(f"{s.name:32s} {s.stiffness / 9.80665:8.2f} {s.rest_length * 1e3:8.2f} {f:8.2f}")
    print("\nParameters (file units; status; source)")
    for path, q in plant.params.items():
        value = "(" + ", ".join(f"{x:g}" for x in q.value) + ")" if isinstance(q.value, list) else q.value
        print(f"  {path:40s} {str(value):>24s} {q.unit:10s} {q.status:9s} {q.source}")
    return 0


def params_markdown(params) -> str:
    """The parameter table of the docs (docs/plant.md; regenerate with ``python -m oculomotor_env.analysis.readme``)."""
    rows = ["| parameter | value | unit | status | source |", "|---|---|---|---|---|"]
    for path, q in params.items():
        value = "(" + ", ".join(f"{x:g}" for x in q.value) + ")" if isinstance(q.value, list) else q.value
        if isinstance(value, float):
            value = f"{value:g}"
        rows.append(f"| `{path}` | {value} | {q.unit} | {q.status} | {q.source.replace('|', '/')} |")
    return "\n".join(rows)


def model_info_dict(plant) -> dict:
    import mujoco

    m, pm = plant.model, plant.plant_model
    arms = plant.moment_arms_mm()
    return {
        "mujoco_version": mujoco.__version__,
        "params": plant.params.origin,
        "nq": m.nq, "nv": m.nv, "nu": m.nu, "na": m.na, "ntendon": m.ntendon,
        "timestep_ms": m.opt.timestep * 1e3,
        "strands": [
            {"name": s.name, "max_force_g": s.max_force / 9.80665e-3, "optimal_length_mm": s.optimal_length * 1e3,
             "tendon_slack_mm": s.tendon_slack * 1e3, "vmax_L0_per_s": s.vmax,
             "length_at_primary_mm": float(plant.strand_length_mm[i]), "moment_arm_mm": arms[i].tolist()}
            for i, s in enumerate(pm.strands)
        ],
        "suspensions": [
            {"name": s.name, "stiffness_g_per_mm": s.stiffness / 9.80665, "rest_length_mm": s.rest_length * 1e3}
            for s in pm.suspensions
        ],
        "parameters": {p: {"value": q.value, "unit": q.unit, "status": q.status, "source": q.source}
                       for p, q in plant.params.items()},
    }


@command("model info", cmd_model_info, help="print strands, suspensions and parameters with units and sources")
def model_info_arguments(p: argparse.ArgumentParser) -> None:
    add_params(p)
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print as JSON")
    fmt.add_argument("--markdown", action="store_true", help="print the parameter table as markdown (the documentation's)")


def cmd_model_export(args) -> int:
    plant = _plant(args)
    path = Path(args.path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(plant.plant_model.to_xml())
    tmp.replace(path)
    print(f"wrote {path} (open it with: python -m mujoco.viewer --mjcf {path})")
    return 0


@command("model export", cmd_model_export, help="write the compiled model as MJCF XML", outputs=[("path", "file", "path")])
def model_export_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("path", help="output .xml path")
    add_params(p)


# ------------------------------------------------------------------ reproduction and calibration


def _effort_weights_arg(text: str | None) -> dict | None:
    """``--effort-weights SR=4,IR=4`` -> {"SR": 4.0, "IR": 4.0}; the controller checks names and range."""
    if not text:
        return None
    weights = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        try:
            weights[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise CLIError(f"--effort-weights: {item!r} is not NAME=VALUE (for example SR=4,IR=4)")
    return weights


def cmd_reproduce(args) -> int:
    from oculomotor_env.analysis.plant.reproduce import reproduce

    positions = np.arange(-30.0, 30.0 + 1e-9, args.step)
    weights = _effort_weights_arg(args.effort_weights)
    kwargs = {"effort_weights": weights} if weights else None
    if weights:  # a bad name or value fails here, before any output is written
        from agents.qp import effort_weight_vector

        effort_weight_vector(weights)
    results = reproduce(args.out, positions=positions, settle=args.settle, params=args.params, progress=not args.quiet,
                        controller_kwargs=kwargs, variant=args.variant)
    checks = results["checks"]
    n_pass = sum(1 for c in checks if c["pass"])
    for c in checks:
        print(f"  [{'pass' if c['pass'] else 'FAIL'}] {c['name']}: {c['value']} (target {c['target']})")
    print(f"{n_pass} of {len(checks)} checks pass; wrote {Path(args.out) / 'report.md'}, results.json and figures")
    return 0


@command("reproduce", cmd_reproduce, help="reproduce the paper's figures, Table 1 and torsion, with checks",
         outputs=[("out", "dir", "--out")])
def reproduce_arguments(p: argparse.ArgumentParser) -> None:
    add_params(p)
    p.add_argument("--out", default=default_output("reproduction"), help="output folder (default %(default)s)")
    p.add_argument("--step", type=float, default=5.0, help="horizontal position step of Figures 2-3, deg (default 5)")
    p.add_argument("--settle", type=float, default=0.3, help="fixation settling time, s (default 0.3)")
    p.add_argument("--effort-weights", default=None, metavar="NAME=K,...",
                   help="QP effort-weight multipliers per strand, e.g. SR=4,IR=4,SO=4,IO=4 (default: all 1, the paper's cost)")
    add_variant(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_tune_pulleys(args) -> int:
    from oculomotor_env.analysis.plant.tune import tune, write_params
    from oculomotor_env.params import default_params_path, load_params

    params = load_params(args.params)
    if args.variant == "four_recti":  # the vertical recti's tubes (the horizontal ones are the default plant's)
        from oculomotor_env.analysis.plant.tune import tune_vertical_recti

        result = tune_vertical_recti(args.out, params=params, progress=not args.quiet)
        for r in result["candidates"]:
            print(f"  tethers {r['candidate']['sideways_stiffness']:g} gf/mm: largest |sideslip| {r['max_abs_sideslip_mm']:.2f} mm, suspensions up to "
                  f"{max(r['suspension_max_g'].values()):.1f} g, APH slope (validation) "
                  + ", ".join(f"{m} {v:.2f}" for m, v in r["aph_slope_validation"].items())
                  + f"; failed: {', '.join(r['failed']) or 'none'}")
        print(f"evaluated {len(result['candidates'])} candidates; best: {result['best']['candidate']}; "
              f"wrote {Path(args.out) / 'tuning_vertical_recti.json'}")
        if args.write_params:
            src = args.params or default_params_path()
            write_params(result["best"]["overrides"], src, args.write_params,
                         "fitted to the SR/IR sideslip bound of 0.4 mm by `oculomotor tune-pulleys --variant four_recti` "
                         "(oculomotor_env/analysis/tune.py)", status="fitted")
            print(f"  wrote {args.write_params} with the best values")
        return 0
    result = tune(args.out, params=params, progress=not args.quiet)
    best = result["best"]
    print(f"evaluated {len(result['candidates'])} candidates; best: {best['candidate']}")
    print(f"  Table 1 mean |sim - empirical| {best['table1_mean_abs_diff_mm']:.3f} mm, suspension forces "
          f"{best['suspension_min_g']:.2f}-{best['suspension_max_g']:.2f} g, failed: {best['failed'] or 'none'}")
    print(f"  wrote {Path(args.out) / 'tuning.json'}")
    if args.write_params:
        src = args.params or default_params_path()
        write_params(best["overrides"], src, args.write_params,
                     "tuned by `oculomotor tune-pulleys` (oculomotor_env/analysis/tune.py); estimate")
        print(f"  wrote {args.write_params} with the best values")
    return 0


@command("tune-pulleys", cmd_tune_pulleys, help="grid-search the pulley suspensions against Table 1 and Figure 3",
         outputs=[("out", "dir", "--out"), ("write_params", "file", "--write-params")])
def tune_pulleys_arguments(p: argparse.ArgumentParser) -> None:
    add_params(p)
    p.add_argument("--out", default=default_output("tuning"), help="output folder for tuning.json (default %(default)s)")
    p.add_argument("--write-params", default=None, help="write a parameter TOML with the best values")
    p.add_argument("--variant", choices=("horizontal", "four_recti"), default="horizontal",
                   help="horizontal: the LR and MR tubes against Table 1 and Figure 3 (default); four_recti: the SR "
                        "and IR tubes' transverse tethers of that variant against the sideslip bound")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_calibrate(args) -> int:
    from oculomotor_env.analysis.plant.calibrate import calibrate

    out = Path(args.out)
    r = calibrate(out, budget=args.budget, workers=args.workers, params=args.params, quick=args.quick,
                  progress=not args.quiet)
    fitted = r["validation"]["fitted"]["checks"]
    _print_target_rows(fitted)
    print(f"objective {r['start']['objective']:.4g} -> {r['best']['objective']:.4g} over {r['completed']} candidates; "
          f"{sum(c['pass'] for c in fitted)} of {len(fitted)} targets pass")
    alt = r["validation"].get("most_passing")
    if alt is not None:
        print(f"trial {r['most_passing_trial']} passes the most objective targets ({r['trade_off'][0]['passes']}): "
              f"{sum(c['pass'] for c in alt['checks'])} of {len(alt['checks'])} in validation (report: Trade-off)")
    print(f"wrote {out / 'calibration.json'}, {out / 'report.md'} and {r['fitted_params']}")
    return 0


def _print_target_rows(checks) -> None:
    """One line per physiology target (``physiology.check_all`` rows)."""
    for c in checks:
        value = f"{c['value']:.4g}" if isinstance(c["value"], float) else c["value"]
        print(f"  [{'pass' if c['pass'] else 'FAIL'}] ({c['role']}) {c['description']}: {value} (target {c['target']})")


@command("calibrate", cmd_calibrate, help="identify the plant's mechanics against human data (CMA-ES, resumable)",
         outputs=[("out", "dir", "--out")])
def calibrate_arguments(p: argparse.ArgumentParser) -> None:
    add_params(p)
    p.add_argument("--out", default=default_output("calibration"),
                   help="output folder (default %(default)s); rerun to resume")
    p.add_argument("--budget", type=int, default=200, help="candidates to evaluate in total (default 200)")
    p.add_argument("--workers", type=int, default=2, help="parallel worker processes (default 2)")
    p.add_argument("--quick", action="store_true", help="tiny catapult sets and fixation sweep (for tests)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_listing(args) -> int:
    from oculomotor_env.analysis.plant.listing import PLANTS, run

    variants = PLANTS if args.variant == "both" else (args.variant,)
    if not 2.0 <= args.grid_deg <= 30.0:
        print(f"error: --grid-deg {args.grid_deg:g} is outside [2, 30]", file=sys.stderr)
        return 2
    if not 0.1 <= args.hold_s <= 10.0:
        print(f"error: --hold-s {args.hold_s:g} is outside [0.1, 10]", file=sys.stderr)
        return 2
    r = run(args.out, variants, grid_deg=args.grid_deg, hold_s=args.hold_s, progress=not args.quiet)
    for variant, res in r["results"].items():
        for c, s in res["summary"].items():
            print(f"{variant:10s} {c:16s} torsion SD {s['torsion_sd_deg']:.3f} deg, mean |torsion| "
                  f"{s['torsion_mean_abs_deg']:.3f} deg ({s['n']} tertiary positions)")
    print(f"wrote {r['report']}, {r['figure']}")
    return 0


@command("listing", cmd_listing, help="Listing's law from the plant: torsion in tertiary gaze under controllers "
                                      "that know only the 2-D target", outputs=[("out", "dir", "--out")])
def listing_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--variant", choices=("both", "horizontal", "four_recti"), default="both",
                   help="plant(s) to measure (default both, side by side)")
    p.add_argument("--out", default=default_output("listing"), help="output folder (default %(default)s)")
    p.add_argument("--grid-deg", type=float, default=10.0, help="spacing of the positions within +/-30 deg "
                                                               "(default 10)")
    p.add_argument("--hold-s", type=float, default=2.0, help="seconds each innervation is held before the "
                                                            "reading (default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_variant(args) -> int:
    from oculomotor_env.analysis.plant.variant import run

    if args.listing is not None and not (Path(args.listing) / "listing.json").exists():
        print(f"error: --listing {args.listing}: no listing.json there (run `oculomotor listing --out {args.listing}`)",
              file=sys.stderr)
        return 2
    if args.random < 0:
        print(f"error: --random {args.random} must be >= 0", file=sys.stderr)
        return 2
    if args.agent is not None and not Path(args.agent).exists():
        print(f"error: --agent {args.agent}: no such agent folder", file=sys.stderr)
        return 2
    try:
        r = run(args.out, listing_dir=args.listing, n_random=args.random, quick=args.quick, progress=not args.quiet,
                agent=args.agent, reuse=args.reuse)
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for v, res in r["physiology"].items():
        print(f"{v:10s} physiology {sum(c['pass'] for c in res['checks'])} of {len(res['checks'])} targets pass; "
              f"reproduction {sum(c['pass'] for c in r['reproduction'][v]['checks'])} of "
              f"{len(r['reproduction'][v]['checks'])} checks")
    print(f"wrote {r['report']}")
    return 0


@command("variant", cmd_variant, help="the four-recti variant against the default plant, every stated target side by side",
         outputs=[("out", "dir", "--out")])
def variant_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default=default_output("variant"), help="output folder (default %(default)s)")
    p.add_argument("--listing", default=None, metavar="DIR",
                   help="folder with the Listing results (listing.json from `oculomotor listing`) to include")
    p.add_argument("--random", type=int, default=1000,
                   help="random bang-bang sequences for the catapult ratio (default 1000)")
    p.add_argument("--agent", default=None, metavar="PATH",
                   help="a trained agent on the variant to evaluate beside the QP (its layers, its torsion)")
    p.add_argument("--reuse", action="store_true",
                   help="take the plant measurements from an earlier run in --out (only the agent is measured)")
    p.add_argument("--quick", action="store_true", help="8 sequences and 3-position sweeps (for tests)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_capacity(args) -> int:
    from oculomotor_env.analysis.plant.capacity import RATIO_TARGETS, check_agent, load_candidates, ratios_met, run
    from oculomotor_env.analysis.plant.listing import PLANTS

    try:
        load_candidates(args.candidates)  # a bad file fails before any measurement
    except (OSError, ValueError) as e:
        print(f"error: --candidates: {e}", file=sys.stderr)
        return 2
    missing = [a for a in args.agents if not Path(a).exists()]
    if missing:
        print(f"error: --agents: no such agent folder: {', '.join(missing)}", file=sys.stderr)
        return 2
    try:
        for a in args.agents:
            check_agent(a)
    except ValueError as e:
        print(f"error: --agents: {e}", file=sys.stderr)
        return 2
    variants = PLANTS if args.variant == "both" else (args.variant,)
    r = run(args.out, variants, candidates=args.candidates, scan_a=(1.0,) if args.quick else None,
            scan_b=(1.0,) if args.quick else None, agents=args.agents, progress=not args.quiet)
    for v, res in r["results"].items():
        rows = {"as built": res["as_built"], **res["candidates"]}
        met = [n for n, row in rows.items() if ratios_met(row)]
        scan = [p for p in res["scan"] if ratios_met(p)]
        print(f"{v:10s} " + ", ".join(f"{k.removeprefix('capacity_')} {res['as_built']['values'][k]:.3f}"
                                      for k in RATIO_TARGETS)
              + f"; all ratios met by: {', '.join(met) or 'no candidate'}; scan {len(scan)} of {len(res['scan'])} points")
    print(f"wrote {r['report']}")
    return 0


@command("capacity", cmd_capacity, help="direction-specific capacity: as built, sourced candidates and a scan of "
         "the vertical muscles' strength, on both plants", outputs=[("out", "dir", "--out")])
def capacity_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default=default_output("capacity"), help="output folder (default %(default)s)")
    p.add_argument("--variant", choices=("both", "horizontal", "four_recti"), default="both",
                   help="which plant(s) to measure (default both)")
    p.add_argument("--candidates", default=None, metavar="FILE",
                   help="candidates TOML (default: the packaged oculomotor_env/params/capacity_candidates.toml)")
    p.add_argument("--agents", nargs="*", default=[], metavar="PATH",
                   help="trained 2-D saccade agents (folders) whose own saccades in each direction are measured "
                        "beside the QP's")
    p.add_argument("--quick", action="store_true", help="the scan's single point a = b = 1 (for tests)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_physiology(args) -> int:
    from oculomotor_env.analysis.plant.calibrate import check_plant

    r = check_plant(args.params, n_random=args.random, quick=args.quick, progress=not args.quiet, variant=args.variant)
    _print_target_rows(r["checks"])
    from oculomotor_env.analysis.plant.physiology import reported_rows

    for row in reported_rows(r["values"]):  # measured and reported, not required of the plant
        side = "on the human side of" if row["human_side"] else "beyond"
        print(f"  [reported] {row['description']}: {row['value']:.4g} ({side} the human {row['human']})")
    print(f"{sum(c['pass'] for c in r['checks'])} of {len(r['checks'])} targets pass ({r['params']}, variant "
          f"{args.variant}, {r['n_random']} random bang-bang sequences)")
    if args.out:
        out = Path(args.out)
        tmp = out.with_name(out.name + ".tmp")
        tmp.write_text(json.dumps(r, indent=1, default=float))
        tmp.replace(out)
        print(f"wrote {out}")
    return 0


@command("physiology", cmd_physiology, help="every physiology target on a plant parameter file, no fitting",
         outputs=[("out", "file", "--out")])
def physiology_arguments(p: argparse.ArgumentParser) -> None:
    add_params(p)
    p.add_argument("--out", default=None, help="also write the measurements as JSON to this file")
    p.add_argument("--random", type=int, default=1000,
                   help="random bang-bang sequences for the catapult ratio (default 1000, the calibration's validation)")
    p.add_argument("--quick", action="store_true", help="8 sequences and a 3-position fixation sweep (for tests)")
    add_variant(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_load_sharing(args) -> int:
    from oculomotor_env.analysis.plant.listing import PLANTS
    from oculomotor_env.analysis.plant.load_sharing import run

    if not 0 <= args.family <= 10000:
        print(f"error: --family {args.family}: need 0 (skip) to 10000 plants", file=sys.stderr)
        return 2
    variants = PLANTS if args.variant == "both" else (args.variant,)
    r = run(args.out, variants, params=args.params, progress=not args.quiet, family=args.family)
    for v, res in r["plants"].items():
        on = {row["position_deg"]: row["insertion_g"] for row in res["fixations"]}
        ext = {mu: res["capacity"][mu]["extreme"][0] for mu in ("LR", "MR")}
        print(f"{v:10s} insertional force at 30 deg in the field LR {on[30.0]['LR']:.1f} g, MR {on[-30.0]['MR']:.1f} g; "
              f"OFF LR {on[-30.0]['LR']:.1f} g, MR {on[30.0]['MR']:.1f} g; 45 deg reached LR {ext['LR']['reached_deg']:.1f}, "
              f"MR {ext['MR']['reached_deg']:.1f} deg")
    if r["family"]:
        sm = r["family"]["summary"]
        print(f"plant family ({sm['plants']} plants): largest antagonist GL innervation 30 deg OFF "
              f"{sm['antagonist_gl_innervation_max']:.2g}; members with both layers active there "
              f"{sm['members_with_both_layers_active']}; with Collins' minimum {sm['members_with_a_collins_minimum']}")
    print(f"wrote {r['report']}")
    return 0


@command("load-sharing", cmd_load_sharing, help="who carries the fixation load and why: strand torques, moment arms, "
         "the static sharing problem, force-length capacity, the layer coupling, passive length-tension",
         outputs=[("out", "dir", "--out")])
def load_sharing_arguments(p: argparse.ArgumentParser) -> None:
    add_params(p)
    p.add_argument("--out", default=default_output("load_sharing"), help="output folder (default %(default)s)")
    p.add_argument("--variant", choices=("both", "horizontal", "four_recti"), default="both",
                   help="which plant(s) to measure (default both)")
    p.add_argument("--family", type=int, default=48, metavar="N",
                   help="also measure the antagonist on N plants spread over the calibrated parameters' ranges and the "
                        "elements of the OFF-direction force (about 6 s each; 0: skip; default %(default)s)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def cmd_effort_diagnosis(args) -> int:
    from oculomotor_env.analysis.study.effort import run

    if not Path(args.config).is_file():
        raise CLIError(f"no such sweep config: {args.config}")
    r = run(args.config, args.out, params=args.params, episodes=args.episodes, seed=args.seed, progress=not args.quiet)
    for name, row in r["cells"].items():
        d = row.get("qp_minus_agents")
        if d:
            print(f"{name:18s} QP return - agents' {d['mean']:+.1f} ({d['agents_below_qp']} of {d['agents']} agents below the QP)")
    print(f"wrote {r['report']}")
    return 0


@command("effort-diagnosis", cmd_effort_diagnosis, help="a sweep's agents and the QP on the agents' own reward, term by "
         "term; effort and OL - GL against env steps; what an untrained policy commands", outputs=[("out", "dir", "--out")])
def effort_diagnosis_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", help="the sweep config whose committed trial store is scored (e.g. training/sweeps/ol_gl_v2.yaml)")
    add_params(p)
    p.add_argument("--out", default=default_output("effort_diagnosis"), help="output folder (default %(default)s)")
    p.add_argument("--episodes", type=int, default=None, help="evaluation episodes (default: the config's evaluation)")
    p.add_argument("--seed", type=int, default=None, help="first evaluation seed (default: the config's evaluation)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


# ------------------------------------------------------------------ videos, the viewer, start states


def cmd_record(args) -> int:
    import gymnasium as gym

    try:
        import imageio.v2 as imageio
    except ImportError:
        print("error: recording needs imageio and imageio-ffmpeg: pip install 'oculomotor-env[video]'", file=sys.stderr)
        return 2
    env_id = {"fixation": "Oculomotor/Fixation-v0", "saccade": "Oculomotor/Saccade-v0"}[args.task]
    env = gym.make(env_id, render_mode="rgb_array", width=args.width, height=args.height, camera_name=args.camera)
    if args.policy == "qp":
        from agents import QPPolicy

        policy = QPPolicy(env)
    else:
        policy = None
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp" + out.suffix)
    fps = args.fps
    summary = []
    with imageio.get_writer(tmp, fps=fps, macro_block_size=1) as writer:
        for ep in range(args.episodes):
            obs, info = env.reset(seed=args.seed + ep)
            writer.append_data(env.render())
            done = False
            while not done:
                if policy is None:
                    action = env.action_space.sample()
                else:
                    action, _ = policy.predict(obs, deterministic=True)
                obs, r, term, trunc, info = env.step(action)
                writer.append_data(env.render())
                done = term or trunc
            summary.append(info)
            print(f"episode {ep}: target {np.round(info['target_deg'], 1).tolist()} deg, final error "
                  f"{info['gaze_error_deg']:.2f} deg, success {info['is_success']}")
    tmp.replace(out)
    slow = 1.0 / (fps * env.unwrapped.control_interval)
    print(f"wrote {out} ({args.episodes} episodes, {fps} fps = {slow:.0f}x slow motion)")
    env.close()
    return 0


@command("record", cmd_record, help="write a video of a policy on a task (needs the video extra)",
         outputs=[("out", "file", "--out")])
def record_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", choices=["qp", "random"], default="qp")
    p.add_argument("--task", choices=["fixation", "saccade"], default="saccade")
    p.add_argument("--out", default=default_output("record", "saccade_qp.mp4"), help="output .mp4 (default %(default)s)")
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--fps", type=int, default=50, help="frames per second of the video (one frame per action)")
    p.add_argument("--camera", choices=["lateral", "oblique"], default="lateral")
    p.add_argument("--width", type=int, default=480)
    p.add_argument("--height", type=int, default=360)


def cmd_view(args) -> int:
    from oculomotor_env.viewer import NoDisplayError, launch

    try:
        state = launch(policy=args.policy, task=args.task, seed=args.seed, realtime=args.speed)
    except NoDisplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"viewed {state.steps} steps, {state.episodes} episodes")
    return 0


@command("view", cmd_view,
         help="MuJoCo's interactive viewer with a controller driving the eye (needs a display)")
def view_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", default="qp", help="qp (the QP controller) or the path of a trained agent (default qp)")
    p.add_argument("--task", choices=["saccade", "fixation"], default=None,
                   help="default: saccade for qp, the agent's own task for a path")
    p.add_argument("--seed", type=int, default=0, help="reset seed of the first episode (default 0)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="simulated seconds per wall-clock second (default 1: real time; 0.1: ten times slower)")


def cmd_cache_start_states(args) -> int:
    from oculomotor_env.envs.start_states import ship_default_states

    from oculomotor_env.envs.start_states import _cache_dir

    n = int(np.floor(args.range / args.grid + 1e-9))
    axis = np.arange(-n, n + 1) * args.grid
    gazes = [(float(h), 0.0) for h in axis] + [(float(h), float(v)) for h in axis for v in axis if v != 0.0]
    path = ship_default_states(gazes, Path(args.out) if args.out else _cache_dir(), prune=args.prune)
    print(f"wrote {path} ({len(gazes)} settled fixation states)")
    return 0


@command("cache-start-states", cmd_cache_start_states, help="(developers) compute settled-fixation start states",
         outputs=[("out", "dir", "--out")])
def cache_start_states_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--grid", type=float, default=5.0, help="grid spacing, deg (default 5, as the envs)")
    p.add_argument("--range", type=float, default=30.0, help="grid half-width, deg (default 30)")
    p.add_argument("--out", default=None,
                   help="folder for the .npz (default: the user cache, ~/.cache/oculomotor_env); to update the "
                        "packaged file, developers pass --out oculomotor_env/data explicitly")
    p.add_argument("--prune", action="store_true",
                   help="remove the other fixation_states_*.npz files in the folder after writing")


# ------------------------------------------------------------------ training, sweeps, learning curves


def cmd_train(args) -> int:
    try:
        from training.train import parse_env_kwargs, train
    except ImportError as e:
        print(f"error: training needs the train extra ({e}): pip install -e '.[train]' -c constraints.txt", file=sys.stderr)
        return 2
    if args.resume is None and args.task is None:
        print("error: --task is required unless --resume is given", file=sys.stderr)
        return 2
    try:
        out = train(task=args.task, algo=args.algo, timesteps=args.timesteps, seed=args.seed, config=args.config,
                    out=args.out, resume=args.resume, env_kwargs_override=parse_env_kwargs(args.env_kwargs),
                    n_envs=args.n_envs, eval_freq=args.eval_freq, eval_episodes=args.eval_episodes,
                    checkpoint_freq=args.checkpoint_freq, progress=not args.quiet,
                    command="oculomotor " + " ".join(sys.argv[1:]), vec=args.vec, trust=args.trust,
                    bc=args.bc, **({"bc_epochs": args.bc_epochs} if args.bc_epochs is not None else {}),
                    dagger=args.dagger, dagger_episodes=args.dagger_episodes, critic_warmup=args.critic_warmup,
                    init_from=args.init_from)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"done: {out}{_last_evaluation(out)}")
    return 0


def _last_evaluation(out) -> str:
    """A run's last evaluation (its evaluations.json) as a suffix of the closing line; empty if there is none."""
    try:
        last = json.loads((Path(out) / "evaluations.json").read_text())[-1]
        return (f" (last evaluation at {last['timesteps']} steps: endpoint error {last['endpoint_error_deg']:.3f} deg, "
                f"success {last['success_rate']:.2f})")
    except (OSError, ValueError, LookupError, TypeError):
        return ""


def _train_outputs(args) -> list[tuple[str, str, str]]:
    """The run folder that train writes: --resume's (which must exist), --out, or the default."""
    if args.resume is not None:
        if not Path(args.resume).is_dir():
            raise CLIError(f"--resume {Path(args.resume)}: not a folder (a run folder written by oculomotor train)")
        return [(args.resume, "dir", "--resume")]
    if args.out is None and args.task is not None:
        return [(f"runs/{args.task}_{args.algo}_seed{args.seed}", "dir", "--out")]
    return [] if args.out is None else [(args.out, "dir", "--out")]


@command("train", cmd_train, help="train a stable-baselines3 agent (needs the train extra)", outputs=_train_outputs)
def train_arguments(p: argparse.ArgumentParser) -> None:
    # training.train.TASKS (not imported here: the train extra may be missing)
    p.add_argument("--task", choices=["fixation", "saccade", "binocular_fixation", "binocular_saccade", "pursuit",
                                      "binocular_pursuit"], default=None)
    p.add_argument("--algo", choices=["ppo", "sac"], default="ppo")
    p.add_argument("--timesteps", type=int, default=None, help="total timesteps (default: the config's n_timesteps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--config", default=None, help="RL Zoo-format YAML (default training/configs/<algo>.yml)")
    p.add_argument("--out", default=None, help="run folder (default runs/<task>_<algo>_seed<seed>)")
    p.add_argument("--resume", default=None, help="continue the run in this folder from its latest checkpoint")
    p.add_argument("--env-kwargs", nargs="*", default=None, metavar="KEY=VALUE", help="override env kwargs")
    p.add_argument("--n-envs", type=int, default=None, help="parallel environments (default: the config's)")
    p.add_argument("--vec", choices=["auto", "dummy", "subproc", "batched"], default=None,
                   help="how the environments run: auto (the batched env when n_envs > 1, subprocesses for the "
                        "pursuit tasks, which have no batched env), dummy, subproc, or batched (the native batched "
                        "env, physics on threads; default auto)")
    p.add_argument("--eval-freq", type=int, default=None, help="steps between evaluations (default 20000; on --resume: the run's)")
    p.add_argument("--eval-episodes", type=int, default=None, help="episodes per evaluation (default 20; on --resume: the run's)")
    p.add_argument("--checkpoint-freq", type=int, default=None, help="steps between checkpoints (default 50000; on --resume: the run's)")
    p.add_argument("--trust", action="store_true",
                   help="allow resuming from a legacy pickled vecnormalize .pkl (a pickle can run code: only your own runs)")
    p.add_argument("--bc", default=None, metavar="DATASET",
                   help="warm-start a new run by behaviour cloning on this Minari dataset (a folder or an id; "
                        "written by oculomotor dataset)")
    p.add_argument("--bc-epochs", type=int, default=None, help="epochs of behaviour cloning (default 20)")
    p.add_argument("--init-from", default=None, metavar="AGENT",
                   help="start a new run from a trained agent's weights and normalisation (fine-tuning, e.g. with "
                        "--env-kwargs condition=abducens_palsy_partial); same env, algorithm and network")
    p.add_argument("--dagger", type=int, default=0, metavar="N",
                   help="with --bc: N DAgger iterations after the clone (the QP labels the states the policy visits; "
                        "default 0)")
    p.add_argument("--dagger-episodes", type=int, default=20, metavar="E",
                   help="episodes per DAgger iteration (default 20)")
    p.add_argument("--critic-warmup", type=int, default=0, metavar="STEPS",
                   help="RL steps with the actor held fixed while the critic learns (after a warm start; default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_sweep(args) -> int:
    try:
        from training.sweep import sweep
    except ImportError as e:
        print(f"error: sweeps need the sweep extra ({e}): pip install -e '.[sweep]' -c constraints.txt", file=sys.stderr)
        return 2
    try:
        import ray  # noqa: F401
    except ImportError as e:
        print(f"error: sweeps need Ray Tune ({e}): pip install -e '.[sweep]' -c constraints.txt", file=sys.stderr)
        return 2
    r = sweep(args.config, out=args.out, address=args.address, max_concurrent=args.max_concurrent,
              resume=args.resume, num_cpus=args.num_cpus, max_failures=args.max_failures,
              verbose=0 if args.quiet else 1, warm=not args.no_warm, commit=args.commit, only=args.only)
    done = sum(s == "done" for s in r["trials"].values())
    print(f"{r['path']}: {done}/{r['n_trials']} trials done in {r['wall_s']:.0f} s")
    for name, status in sorted(r["trials"].items()):
        if status != "done":
            print(f"  {name}: {status}")
    if r["errors"]:
        print(f"resume: oculomotor sweep {args.config} --resume --out {args.out}", file=sys.stderr)
        return 1
    return 0


@command("sweep", cmd_sweep, help="a Ray Tune sweep of the trainer over a study's factors x seeds (needs the "
                                  "sweep extra)", outputs=[("out", "dir", "--out")])
def sweep_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", help="sweep YAML (training/sweeps/*.yaml; format in training/sweep.py)")
    p.add_argument("--out", default="runs/sweeps", help="storage folder (or URI); the experiment is OUT/<name> "
                                                         "(default %(default)s)")
    p.add_argument("--address", default=None, help="join this Ray cluster (e.g. auto or HOST:6379; default: a "
                                                   "local instance)")
    p.add_argument("--max-concurrent", type=int, default=None, help="trials at once (default: as the CPUs allow)")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray instance (default: all)")
    p.add_argument("--max-failures", type=int, default=0,
                   help="automatic retries of a failed trial from its last checkpoint (default 0: it stays errored "
                        "until --resume)")
    p.add_argument("--resume", action="store_true",
                   help="restore the experiment: errored and unfinished trials continue from their last checkpoint; "
                        "finished trials are not rerun")
    p.add_argument("--commit", action="store_true",
                   help="commit each finished trial's store folder to git as it finishes (a config with store:)")
    p.add_argument("--only", action="append", default=None, metavar="TRIAL",
                   help="run only this trial (its store name, CELL_seedK), in a new experiment: the way to "
                        "reproduce one trial; repeat for several")
    p.add_argument("--no-warm", action="store_true",
                   help="do not compute the saccade start states of each plant before the trials (local runs)")
    p.add_argument("--quiet", action="store_true", help="no Tune progress table")


def cmd_study(args) -> int:
    from oculomotor_env.analysis.study.runner import study_experiment

    if Path(args.experiment).suffix in (".yaml", ".yml") and Path(args.experiment).is_file():
        from oculomotor_env.analysis.study.cells import study_design

        r = study_design(args.experiment, args.out, episodes=args.episodes, seed=args.seed, qp=args.qp,
                         refresh=args.refresh, progress=not args.quiet)
        status = [t["status"] for t in r["trials"]]
        print(f"{status.count('counted')} of {len(status)} trials counted ({status.count('missing')} not run, "
              f"{status.count('failed')} failed); wrote {r['report']}" + "".join(f", {f}" for f in r["figures"]))
        return 0
    r = study_experiment(args.experiment, args.out, episodes=args.episodes, seed=args.seed,
                         progress=not args.quiet, trust=args.trust, workers=args.workers,
                         qp=args.qp)
    cells = r["cells"]
    print(f"{sum(c['n_seeds'] for c in cells)} trials in {len(cells)} cells evaluated; wrote {r['report']}"
          + "".join(f", {f}" for f in r["figures"]))
    return 0


@command("study", cmd_study, help="evaluate every trial of a sweep and write the OL/GL study report",
         outputs=[("out", "dir", "--out")])
def study_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("experiment", help="a designed sweep's config (CONFIG.yaml with cells: and store:, read from its "
                                      "committed store), or a sweep's experiment folder (OUT/<name> of oculomotor sweep)")
    p.add_argument("--refresh", action="store_true", help="(a designed sweep) re-measure every stored trial from its "
                                                         "weights")
    p.add_argument("--out", required=True, help="folder for report.md, study.json and the figures")
    p.add_argument("--episodes", type=int, default=None, help="evaluation episodes per trial (default: the sweep "
                                                              "config's evaluation.episodes)")
    p.add_argument("--seed", type=int, default=None, help="first evaluation seed (default: the config's)")
    p.add_argument("--workers", type=int, default=1, help="evaluation processes (default 1)")
    p.add_argument("--qp", action="store_true", help="also evaluate the QP (constrained and not) on each cell's env")
    p.add_argument("--trust", action="store_true", help="allow agents that need unpickling (see evaluate)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_curves(args) -> int:
    import glob

    from oculomotor_env.analysis.curves import learning_curves

    groups = {}
    for g in args.group:
        label, sep, pattern = g.partition("=")
        if not sep or not label or not pattern:
            print(f"error: --group {g!r}: expected LABEL=GLOB (e.g. 'PPO from scratch=training/runs/fixation_ppo_scratch*')",
                  file=sys.stderr)
            return 2
        runs = sorted(Path(p) for p in glob.glob(pattern) if (Path(p) / "evaluations.json").exists())
        if not runs:
            print(f"error: --group {g!r}: no run folder with evaluations.json matches {pattern}", file=sys.stderr)
            return 2
        groups[label] = runs
    table = learning_curves(groups, args.title or args.name, args.out, args.name, budget=args.max_steps)
    print(json.dumps(table, indent=1))
    print(f"wrote {Path(args.out) / (args.name + '.png')} and curves.json")
    return 0


@command("curves", cmd_curves,
         help="learning curves of groups of training runs against all env steps (figure + curves.json)",
         outputs=[("out", "dir", "--out")])
def curves_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--group", action="append", required=True, metavar="LABEL=GLOB",
                   help="a group of run folders (repeat): its label and a glob of the folders")
    p.add_argument("--name", required=True, help="figure name (NAME.png, and its key in curves.json)")
    p.add_argument("--title", default=None, help="figure title (default: the name)")
    p.add_argument("--max-steps", type=int, default=500_000, help="x axis extent, env steps (default 500000)")
    p.add_argument("--out", default=default_output("curves"), help="output folder (default %(default)s)")


# ------------------------------------------------------------------ evaluation, datasets, speed, soak


def cmd_evaluate(args) -> int:
    from oculomotor_env.analysis.evaluate import evaluate, format_table

    try:
        env_kwargs = None
        if args.env_kwargs:
            from training.train import parse_env_kwargs

            env_kwargs = parse_env_kwargs(args.env_kwargs)
        metrics = evaluate(args.policy, task=args.task, episodes=args.episodes, seed=args.seed, out=args.out,
                           env_kwargs=env_kwargs, progress=not args.quiet, trust=args.trust)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except ImportError as e:
        print(f"error: loading a trained agent needs the train extra ({e}): pip install -e '.[train]' -c constraints.txt",
              file=sys.stderr)
        return 2
    print(format_table(metrics))
    print(f"wrote {Path(args.out) / 'metrics.json'}" + "".join(f", {f}" for f in metrics["figures"]))
    return 0


@command("evaluate", cmd_evaluate, help="metrics and figures of a policy over seeded episodes (metrics.json)",
         outputs=[("out", "dir", "--out")])
def evaluate_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", default="qp", help="qp, qp-unconstrained, random or the path of a trained agent (default qp)")
    p.add_argument("--task", choices=["fixation", "saccade", "pursuit", "binocular_fixation", "binocular_saccade",
                                      "binocular_pursuit"], default=None,
                   help="default: the agent's own for a path, else saccade")
    p.add_argument("--episodes", type=int, default=100, help="episodes; episode i uses reset seed S + i (default 100)")
    p.add_argument("--seed", type=int, default=0, help="first reset seed S (default 0)")
    p.add_argument("--out", required=True, help="output folder for metrics.json and the figures")
    p.add_argument("--env-kwargs", nargs="*", default=None, metavar="KEY=VALUE",
                   help="env kwargs, parsed as train's (e.g. directions=2d motor_noise=0.1); for a trained agent "
                        "they override the agent's own")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--trust", action="store_true",
                   help="allow an agent that needs unpickling (legacy vecnormalize.pkl, a policy not rebuildable from "
                        "meta.json); a pickle can run code: only for agents from a source you trust")


def cmd_binocular_checks(args) -> int:
    from oculomotor_env.analysis.binocular_checks import binocular_checks

    r = binocular_checks(args.policy, out=args.out, progress=not args.quiet, trust=args.trust)
    print(f"disconjugacy (abducting eye faster, transient divergence): {'pass' if r['disconjugacy_pass'] else 'fail'}"
          f" ({r['n_pass']} of {r['n']} saccades)")
    c = r["vergence"]["check"]
    print(f"vergence peak velocity at 4 deg (human 19.6-31.2 converging, 16.0-28.0 diverging): "
          f"{c['convergence']['value']:.1f} / {c['divergence']['value']:.1f} deg/s, {'pass' if r['vergence']['pass'] else 'fail'}")
    print(f"wrote {Path(args.out) / 'report.md'}, {Path(args.out) / 'checks.json'}")
    return 0


@command("binocular-checks", cmd_binocular_checks,
         help="disconjugate horizontal saccades (Collewijn et al. 1988), Hering's law and the vergence main sequence "
              "on BinocularSaccade-v0",
         outputs=[("out", "dir", "--out")])
def binocular_checks_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", default="qp", help="qp (the binocular QP) or the folder of a trained BinocularSaccade-v0 agent")
    p.add_argument("--out", required=True, help="output folder for report.md and checks.json")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--trust", action="store_true", help="allow an agent that needs unpickling (a source you trust only)")


def cmd_pursuit_checks(args) -> int:
    from oculomotor_env.analysis.pursuit_checks import pursuit_checks

    r = pursuit_checks(args.policy, out=args.out, progress=not args.quiet)
    c = r["checks"]
    print(f"smooth gain < 0.95 (Collewijn & Tamminga 1984): {'pass' if c['smooth_gain_below']['pass'] else 'fail'} "
          f"(largest {c['smooth_gain_below']['value']:.3f}); lag at 1.6 Hz 18.5-74 deg (Baloh et al. 1988): "
          f"{'pass' if c['lag_at_1_6_hz']['pass'] else 'fail'} ({c['lag_at_1_6_hz']['value']:.1f} deg)")
    print(f"wrote {Path(args.out) / 'report.md'}, {Path(args.out) / 'checks.json'}")
    return 0


@command("pursuit-checks", cmd_pursuit_checks,
         help="pursuit gain and phase against frequency on Pursuit-v0, against human data (Baloh et al. 1988; "
              "Collewijn & Tamminga 1984)",
         outputs=[("out", "dir", "--out")])
def pursuit_checks_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", default="qp", help="qp (the QP) or the folder of a trained Pursuit-v0 agent")
    p.add_argument("--out", required=True, help="output folder for report.md and checks.json")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_hess(args) -> int:
    from oculomotor_env.analysis.clinic.checks import write_outputs
    from oculomotor_env.analysis.clinic.hess import POSITIONS_9, hess_chart, strict_hering_drift
    from oculomotor_env.analysis.evaluate import _progress

    fine = tuple((h, v) for v in (30.0, 15.0, 0.0, -15.0, -30.0) for h in (-30.0, -15.0, 0.0, 15.0, 30.0))
    positions = fine if args.positions == "fine" else POSITIONS_9
    condition = None if args.condition in (None, "none", "healthy") else args.condition
    update, close = _progress(2 * len(positions), not args.quiet, "hess")
    try:
        chart = hess_chart(condition, eye=args.eye, positions=positions, progress=update, variant=args.variant)
    finally:
        close()
    strict = strict_hering_drift(POSITIONS_9) if condition is None else None
    checks = write_outputs(chart, args.out, strict)
    for c in checks:
        print(f"{c['check']}: {c['value']} (target {c['target']}): {c['result']}")
    print(f"wrote {Path(args.out) / 'report.md'}, hess.json, hess.png")
    return 0


@command("hess", cmd_hess,
         help="the Hess chart of a palsy or a surgery (each eye fixing in turn, Hering's law), with its expected pattern",
         outputs=[("out", "dir", "--out")])
def hess_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--condition", default=None,
                   help="a named condition or surgery of oculomotor_env/params/conditions.toml (none: the healthy plant)")
    p.add_argument("--eye", choices=("R", "L"), default="R", help="the eye with the condition (default R)")
    from oculomotor_env.params import DEFAULT_VARIANT, VARIANTS

    p.add_argument("--variant", choices=tuple(VARIANTS), default=DEFAULT_VARIANT,
                   help="the plant of both eyes (default %(default)s; lr_compartments for a compartmental palsy)")
    p.add_argument("--positions", choices=("9", "fine"), default="9",
                   help="9: the diagnostic positions at 15 deg; fine: a 5 x 5 grid to 30 deg (about 3x longer)")
    p.add_argument("--out", required=True, help="output folder for report.md, hess.json and hess.png")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_clinic_dynamics(args) -> int:
    from oculomotor_env.analysis.clinic.dynamics import clinic_dynamics

    r = clinic_dynamics(args.condition, policy=args.policy, out=args.out, pursuit_policy=args.pursuit_policy)
    ratios = ", ".join(f"{x:.2f}" for x in r["abducting_velocity_ratio"])
    print(f"abducting peak velocity, palsied / healthy: {ratios}" + (f" ({r['check']['result']})" if "check" in r else ""))
    print(f"wrote {Path(args.out) / 'report.md'}, dynamics.json")
    return 0


@command("clinic-dynamics", cmd_clinic_dynamics,
         help="saccades and pursuit under a palsy or a surgery against the healthy plant, for the QP or an agent",
         outputs=[("out", "dir", "--out")])
def clinic_dynamics_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--condition", required=True, help="a named condition or surgery of oculomotor_env/params/conditions.toml")
    p.add_argument("--policy", default="qp", help="qp (the QP on the conditioned plant) or a trained Saccade-v0 agent's folder")
    p.add_argument("--pursuit-policy", default=None,
                   help="qp or a trained Pursuit-v0 agent's folder for the pursuit measure (default: the QP when --policy "
                        "is qp, else no pursuit)")
    p.add_argument("--out", required=True, help="output folder for report.md and dynamics.json")


def cmd_compartmental_palsy(args) -> int:
    from oculomotor_env.analysis.clinic.compartmental import UNCERTAINTY, compartmental_question
    from oculomotor_env.analysis.evaluate import _progress

    plants = UNCERTAINTY[:1] if args.packaged_only else UNCERTAINTY
    update, close = _progress(3 * len(plants), not args.quiet, "compartmental-palsy")
    try:
        r = compartmental_question(args.out, uncertainty=plants, progress=update)
    finally:
        close()
    for where, rows in r["comparison"].items():
        sep = [x["measure"] for x in rows if x["separates"]]
        print(f"matched at {where}: separating measures: {', '.join(sep) if sep else 'none'}")
    print(f"wrote {Path(args.out) / 'report.md'}, compartmental.json, hess.png, saccades.png")
    return 0


@command("compartmental-palsy", cmd_compartmental_palsy,
         help="the seed's question: a compartmental LR palsy against a matched partial whole-muscle LR palsy",
         outputs=[("out", "dir", "--out")])
def compartmental_palsy_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output folder for report.md, compartmental.json and the figures")
    p.add_argument("--packaged-only", action="store_true",
                   help="the packaged compartment parameters only, not the range over their uncertainty (5x faster)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_dataset(args) -> int:
    try:
        from oculomotor_env.datasets import make_dataset
        import minari  # noqa: F401
    except ImportError as e:
        print(f"error: datasets need the data extra ({e}): pip install -e '.[data]' -c constraints.txt", file=sys.stderr)
        return 2
    env_kwargs = None
    if args.env_kwargs:
        from training.train import parse_env_kwargs

        env_kwargs = parse_env_kwargs(args.env_kwargs)
    s = make_dataset(args.policy, args.task, args.dataset_episodes, args.seed, args.out, dataset_id=args.dataset_id,
                     force=args.force, action_mode=args.action_mode, env_kwargs=env_kwargs, progress=not args.quiet,
                     trust=args.trust)
    print(f"wrote {s['path']}: {s['episodes']} episodes, {s['steps']} steps of {s['policy']} on {s['env_id']} "
          f"(success {s['success_rate']:.2f}, mean return {s['mean_return']:.2f}) in {s['wall_s']:.1f} s")
    print(f"load it: MINARI_DATASETS_PATH={Path(s['path']).parents[len(Path(s['dataset_id']).parts) - 1]} "
          f"python -c \"import minari; minari.load_dataset('{s['dataset_id']}')\"")
    return 0


@command("dataset", cmd_dataset, help="write a Minari dataset of a policy's episodes (needs the data extra)",
         outputs=[("out", "dir", "--out")])
def dataset_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", default="qp", help="qp, qp-unconstrained, random or the path of a trained agent (default qp)")
    p.add_argument("--task", choices=["fixation", "saccade"], default=None,
                   help="default: the agent's own for a path, else fixation")
    p.add_argument("--episodes", dest="dataset_episodes", type=int, default=100,
                   help="episodes; episode i uses reset seed S + i (default 100, at most 100000)")
    p.add_argument("--seed", type=int, default=0, help="first reset seed S (default 0)")
    p.add_argument("--out", default=None, help="the Minari datasets root (default $MINARI_DATASETS_PATH, else "
                                               "~/.minari/datasets); the dataset goes to OUT/<dataset id>")
    p.add_argument("--dataset-id", default=None, help="default oculomotor/<task>-<policy>-v0")
    p.add_argument("--action-mode", choices=["rectified", "symmetric", "unit"], default="rectified",
                   help="the env's action mode, so the actions stored (default rectified, [-1, 1] with innervation "
                        "max(x, 0): the SB3 configs')")
    p.add_argument("--env-kwargs", nargs="*", default=None, metavar="KEY=VALUE", help="more env kwargs")
    p.add_argument("--force", action="store_true", help="overwrite an existing dataset of the same id")
    p.add_argument("--trust", action="store_true", help="allow an agent that needs unpickling (see evaluate --trust)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_compare(args) -> int:
    from oculomotor_env.analysis.compare import compare

    try:
        result = compare(args.dirs, args.out, labels=args.labels)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(result["table"])
    print(f"wrote {Path(args.out) / 'comparison.md'}" + "".join(f", {f}" for f in result["files"][1:]))
    return 0


@command("compare", cmd_compare, help="side-by-side table and overlay figures of several evaluations",
         outputs=[("out", "dir", "--out")])
def compare_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dirs", nargs="+", help="folders written by oculomotor evaluate")
    p.add_argument("--out", required=True, help="output folder for comparison.md and the figures")
    p.add_argument("--labels", nargs="+", default=None, help="one column label per folder (default: the policy names)")


def cmd_bench(args) -> int:
    from oculomotor_env.bench import main as bench

    if args.time_to_success_cap < 1:
        raise CLIError(f"--time-to-success-cap {args.time_to_success_cap}: need a number of steps >= 1")
    bench(out=args.out, quick=args.quick, quiet=args.quiet, peer=args.peer, time_to_success=args.time_to_success,
          time_to_success_cap=args.time_to_success_cap)
    return 0


@command("bench", cmd_bench, help="speed of the physics, the env, the QP, the vector envs and PPO (bench.json)",
         outputs=[("out", "dir", "--out")])
def bench_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default=None, help="write DIR/bench.json and DIR/bench.md")
    p.add_argument("--quick", action="store_true", help="fewer and shorter repeats (about a minute)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--peer", action="store_true",
                   help="also time the jEyeRL OpenSim eye beside Saccade-v0 (the [peer] extra: opensim; skipped without it)")
    p.add_argument("--time-to-success", action="store_true",
                   help="also time PPO from scratch on Saccade-v0 with the trainer's defaults until an evaluation's success "
                        "rate reaches 0.9 (the train extra; minutes: about 300k-500k steps)")
    p.add_argument("--time-to-success-cap", type=int, default=1_000_000, metavar="STEPS",
                   help="with --time-to-success: stop there if success 0.9 is not reached (default %(default)s)")


def cmd_soak(args) -> int:
    from oculomotor_env.soak import soak

    summary = soak(args.steps, task=args.task, actions=args.actions, seed=args.seed, out=args.out,
                   progress=not args.quiet)
    print(json.dumps({k: v for k, v in summary.items() if k != "first_exceptions" or v}, indent=1))
    if args.out:
        print(f"wrote {args.out}", file=sys.stderr)
    return 0 if summary["ok"] else 1


@command("soak", cmd_soak, help="many random or extreme steps, counting NaN, divergences, exceptions and "
                                "out-of-space observations (JSON summary; exit 1 if any)",
         outputs=[("out", "file", "--out")])
def soak_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--steps", type=int, required=True, help="env steps in all")
    p.add_argument("--task", choices=["fixation", "saccade", "both"], default="both",
                   help="task; both alternates episodes (default)")
    p.add_argument("--actions", choices=["random", "extreme", "bang-bang"], default="random")
    p.add_argument("--seed", type=int, default=0, help="episode i resets with seed S + i; actions from seed S")
    p.add_argument("--out", default=None, help="write the JSON summary to this file")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


# ------------------------------------------------------------------ the open-loop demonstration


def cmd_simulate(args) -> int:
    """A short open-loop demonstration: tonic fixation, a pulse-step, a passive release."""
    from oculomotor_env.plant import STRANDS

    plant = _plant(args)
    tonic = np.full(8, args.tonic)
    plant.reset(innervation=tonic)
    settle = int(round(0.5 / plant.dt))
    plant.step(settle)
    print(f"1. Tonic fixation: all 8 innervations {args.tonic:g} for 0.5 s -> gaze (H, V, T) = "
          f"{_fmt_vec(plant.fick_deg)} deg, tensions (g) "
          + ", ".join(f"{n} {t:.1f}" for n, t in zip(STRANDS, plant.tension_g)))
    h0 = plant.fick_deg[0]
    pulse, step = tonic.copy(), tonic.copy()
    pulse[:2], pulse[2:4] = 1.0, 0.0
    step[:2], step[2:4] = args.tonic + 0.25, max(args.tonic - 0.08, 0.0)
    print(f"2. Open-loop pulse-step on LR (GL, OL = 1 for {args.pulse_ms:g} ms, MR off; then LR {step[0]:.2f}, MR {step[2]:.2f}):")
    print(f"   {'t ms':>6s} {'H deg':>7s} {'V deg':>7s} {'T deg':>7s} {'speed deg/s':>11s} {'LR_GL g':>8s} "
          f"{'LR_OL g':>8s} {'MR_GL g':>8s} {'LR pulley shift x,y,z mm':>26s}")
    n_pulse = int(round(args.pulse_ms * 1e-3 / plant.dt))
    per_row = int(round(0.01 / plant.dt))
    peak = 0.0
    t0 = plant.time
    plant.set_innervation(pulse)
    for k in range(int(round(0.2 / plant.dt))):
        if k == n_pulse:
            plant.set_innervation(step)
        plant.step(1)
        peak = max(peak, plant.eye_speed_deg_s)
        if (k + 1) % per_row == 0:
            f, T = plant.fick_deg, plant.tension_g
            print(f"   {(plant.time - t0) * 1e3:6.0f} {f[0]:7.2f} {f[1]:7.2f} {f[2]:7.2f} {plant.eye_speed_deg_s:11.1f} "
                  f"{T[0]:8.1f} {T[1]:8.1f} {T[2]:8.1f} {_fmt_vec(plant.pulley_shift_mm[0]):>26s}")
    print(f"   amplitude {plant.fick_deg[0] - h0:.1f} deg, peak speed {peak:.0f} deg/s")
    plant.reset(gaze_deg=(20.0, 0.0))
    hs = []
    for _ in range(int(round(1.0 / plant.dt))):
        plant.step(1)
        hs.append(plant.fick_deg[0])
    hs = np.asarray(hs)
    i = int(np.argmax(np.abs(hs - hs[-1]) < abs(20.0 - hs[-1]) / np.e))
    print(f"3. Passive release from 20 deg abduction, no innervation: 1/e time {(i + 1) * plant.dt * 1e3:.1f} ms, "
          f"H after 1 s {hs[-1]:.2f} deg")
    return 0


@command("simulate", cmd_simulate, help="a short open-loop simulation that prints what it did")
def simulate_arguments(p: argparse.ArgumentParser) -> None:
    add_params(p)
    p.add_argument("--tonic", type=float, default=0.12, help="tonic innervation of all strands, 0-1 (default 0.12)")
    p.add_argument("--pulse-ms", type=float, default=60.0, help="LR pulse duration, ms (default 60)")


# ------------------------------------------------------------------ the dispatcher


def package_version() -> str:
    """The installed distribution's version (``importlib.metadata``), as ``oculomotor --version`` prints it."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("oculomotor-env")
    except PackageNotFoundError:
        return "0.0.0+unknown (not installed)"


# numeric options: (low, high, low excluded, unit)
_RANGES = {
    "tonic": (0.0, 1.0, False, ""),
    "pulse_ms": (0.0, 200.0, True, " ms"),
    "step": (0.5, 30.0, False, " deg"),
    "settle": (0.05, 5.0, False, " s"),
    "episodes": (1, 1000, False, ""),
    "dataset_episodes": (1, 100_000, False, ""),
    "seed": (0, 2**31 - 1, False, ""),
    "bc_epochs": (1, 10_000, False, ""),
    "dagger": (0, 1000, False, ""),
    "dagger_episodes": (1, 100_000, False, ""),
    "critic_warmup": (0, 10**10, False, ""),
    "fps": (1, 240, False, ""),
    "timesteps": (1, 10**10, False, ""),
    "steps": (1, 10**10, False, ""),
    "n_envs": (1, 64, False, ""),
    "max_concurrent": (1, 100_000, False, ""),
    "num_cpus": (1, 100_000, False, ""),
    "max_failures": (0, 1000, False, ""),
    "budget": (1, 100_000, False, ""),
    "random": (0, 100_000, False, ""),
    "max_steps": (1000, 10**10, False, ""),
    "workers": (1, 64, False, ""),
    "eval_freq": (1, 10**12, False, ""),
    "eval_episodes": (1, 10**6, False, ""),
    "checkpoint_freq": (1, 10**12, False, ""),
    "grid": (0.5, 30.0, False, " deg"),
    "range": (0.0, 60.0, False, " deg"),
    "width": (16, 4096, False, " px"),
    "height": (16, 4096, False, " px"),
    "speed": (0.0, 10.0, True, ""),
}


def check_output(path, kind: str, flag: str) -> None:
    """Fail now (not after the work) if ``path`` cannot be written: ``kind`` is "dir" or "file".

    Creates the folder (it would be created anyway) and writes and removes a probe file in it,
    which also catches read-only and immutable folders.
    """
    import os

    p = Path(path)
    if kind == "dir":
        if p.exists() and not p.is_dir():
            raise CLIError(f"{flag} {p}: exists and is not a folder")
        folder = p
    else:
        if p.is_dir():
            raise CLIError(f"{flag} {p}: is a folder; give a file path")
        folder = p.parent if str(p.parent) else Path(".")
    ancestor = folder
    while not ancestor.exists() and ancestor.parent != ancestor:
        ancestor = ancestor.parent
    if ancestor.exists() and not ancestor.is_dir():
        raise CLIError(f"{flag} {p}: {ancestor} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".oculomotor-write-probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        if kind == "file" and p.exists():
            with open(p, "ab"):
                pass  # an existing read-only or immutable file cannot be replaced
    except OSError as e:
        raise CLIError(f"{flag} {p}: cannot write there ({e.strerror or e})") from None


def _outputs(args) -> list[tuple[str, str, str]]:
    """(path, "dir"|"file", flag) of everything the subcommand will write."""
    spec = getattr(args, "outputs", ())
    if callable(spec):
        return list(spec(args))
    return [(getattr(args, attr), kind, flag) for attr, kind, flag in spec if getattr(args, attr, None) is not None]


def _check_ranges(args) -> None:
    """Every numeric option of ``_RANGES`` that the command has, in range (else a CLIError naming it)."""
    for name, (lo, hi, lo_open, unit) in _RANGES.items():
        value = getattr(args, name, None)
        if value is not None and not ((lo < value) if lo_open else (lo <= value)) or (value is not None and value > hi):
            flag = "--" + {"dataset_episodes": "episodes"}.get(name, name).replace("_", "-")
            lo_s, hi_s = (f"{x:g}" if isinstance(x, float) else str(x) for x in (lo, hi))
            raise CLIError(f"{flag} {value} is outside {'(' if lo_open else '['}{lo_s}, {hi_s}]{unit}")


def build_parser() -> argparse.ArgumentParser:
    """The parser of every registered command (``COMMANDS``, in registration order)."""
    parser = OneLineParser(prog="oculomotor", description="The bilaminar active-pulley eye plant in MuJoCo.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    groups: dict[str, argparse._SubParsersAction] = {}
    for cmd in COMMANDS.values():
        *group, leaf = cmd.name.split()
        where = sub
        if group:
            name = group[0]
            if name not in groups:
                group_help, dest = GROUPS[name]
                groups[name] = sub.add_parser(name, help=group_help).add_subparsers(dest=dest, required=True)
            where = groups[name]
        p = where.add_parser(leaf, help=cmd.help)
        cmd.arguments(p)
        p.set_defaults(func=cmd.run, outputs=cmd.outputs)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; every error is one line on stderr with exit status 2, argparse's
    through :class:`OneLineParser` (``OCULOMOTOR_DEBUG=1`` shows the traceback of unexpected errors
    instead); status 1 is a command's failing result (soak, sweep)."""
    import os

    args = build_parser().parse_args(argv)
    try:
        _check_ranges(args)
        for path, kind, flag in _outputs(args):
            check_output(path, kind, flag)
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except SystemExit:
        raise
    except CLIError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except Exception as e:  # noqa: BLE001  (one line per error, as documented)
        if os.environ.get("OCULOMOTOR_DEBUG"):
            raise
        text = str(e).strip().splitlines()[0] if str(e).strip() else ""
        known = isinstance(e, (ValueError, OSError, RuntimeError, ImportError))  # their messages name the problem
        print(f"error: {text or type(e).__name__}" if known and text else f"error: {type(e).__name__}: {text}",
              file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
