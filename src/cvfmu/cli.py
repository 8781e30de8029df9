"""The command line: cvfmu build | run | validate | study | tune | host-env | report."""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Callable

from .errors import ChainError, CvfmuError, ScenarioError


def _build(args) -> int:
    from .fmi.build import build_all, build_model_fmu
    from .chains.ssp import pack_all

    if args.native:
        from .native.build import build_native_fmu

        if not args.models:
            raise CvfmuError("cvfmu build --native needs model files (models/fourbar.py is the "
                             "four-bar's symbolic re-derivation, models/tricycle.py the "
                             "tricycle's)")
        if args.name and len(args.models) != 1:
            raise CvfmuError("--name renames one model: give one model file with it")
        dest = Path(args.dest or "fmus/native")
        platforms = tuple(p.strip() for p in args.platforms.split(",") if p.strip())
        for model in args.models:
            fmu = build_native_fmu(Path(model), dest, name=args.name, verbose=args.verbose,
                                   fmi_version=args.fmi, platforms=platforms)
            print(f"built {fmu}")
        return 0
    if args.platforms != "linux64":
        raise CvfmuError("--platforms chooses the binaries of native FMUs: add --native (a "
                         "Python FMU runs wherever its host's Python does)")
    if args.models:  # model files: one FMU each, from its generated code
        dest = Path(args.dest or ".")
        for model in args.models:
            print(f"built {build_model_fmu(Path(model), dest, fmi_version=args.fmi)}")
        return 0

    built = build_all(Path(args.dest) if args.dest else None, fmi_version=args.fmi)
    for fmu in built:
        print(f"built {fmu}")
    if args.fmi == 3:
        return 0  # cross-check files and chains are made from the FMI 2.0 FMUs
    if args.cross_check:
        from .fmi.cross_check import write_all

        for folder in write_all(built, Path(args.cross_check)):
            print(f"cross-check files in {folder}")
    if args.chains and Path(args.chains).is_dir():
        for ssp in pack_all(Path(args.chains), built[0].parent):
            print(f"packed {ssp}")
    return 0


def _load_all(paths, fmu_dir):
    """(the scenes without a problem, every problem of every scene, one line each): each
    scene checked in one pass (:func:`cvfmu.scenes.scenario.examine`), its [study] table
    with it wherever the scene can be read far enough (its FMU, times and outputs)."""
    from .scenes import scenario
    from .scenes.study import study_spec

    loaded, problems = [], []
    for path in paths:
        examined = scenario.examine(path, fmu_dir)
        found = examined.problems
        if examined.scenario is not None and examined.scenario.study:
            try:
                study_spec(examined.scenario, examined.scenario.study)
            except ScenarioError as exc:
                found += exc.problems
        problems += found
        if not found:
            loaded.append(examined.scenario)
    return loaded, problems


def _validate(args) -> int:
    from .chains.ssp import load

    chains = [p for p in args.scenarios if str(p).endswith(".ssp")]
    loaded, problems = _load_all([p for p in args.scenarios if p not in chains], args.fmus)
    for path in chains:
        try:
            chain = load(path)
            print(f"{path}: ok ({len(chain.components)} components, "
                  f"{len(chain.connections)} connections)")
        except ChainError as exc:
            problems += exc.problems
    for line in problems:
        print(line, file=sys.stderr)
    for s in loaded:
        count = len(s.variants)
        print(f"{s.path}: ok ({count} variant{'s' if count != 1 else ''})")
    return min(len(problems), 255)  # an exit status wraps at 256


def _run_chain(path, args) -> int:
    """Run one .ssp in each engine asked for; CSV per engine; the engines compared."""
    from .chains.ssp import load
    from .chains.engines import ENGINES, run_and_record

    engines = list(ENGINES) if args.engine == "all" else args.engine.split(",")
    try:
        chain = load(path)
    except ChainError as exc:
        for line in exc.problems:
            print(line, file=sys.stderr)
        return 2
    summary = run_and_record(chain, engines, Path(args.results), step=args.step,
                             stop=args.stop)
    failed = [e for e, s in summary["engines"].items() if s["status"] != "ok"]
    for engine in failed:
        print(f"{chain.name}/{engine}: {summary['engines'][engine]['status']}", file=sys.stderr)
    return 1 if failed else 0


def _run(args) -> int:
    from .scenes import runner

    failures = 0
    for path in args.scenarios:
        if str(path).endswith(".ssp"):
            code = _run_chain(path, args)
            if code == 2:  # the chain does not load: nothing ran
                return 2
            failures += code
            continue
        from .scenes import scenario

        examined = scenario.examine(path, args.fmus)
        refused = examined.variant_problems
        if examined.scene_problems or examined.scenario is None or \
                len(refused) == len(examined.scenario.variants):  # nothing of it can run
            for line in examined.problems:
                print(line, file=sys.stderr)
            return 2
        # the variants with a problem of their own are not run, the others are
        summary = runner.run(examined.scenario, args.results, progress=not args.quiet,
                             refused=refused)
        for v in summary["variants"]:
            if v.get("refused"):
                failures += 1
                prefix = f"{examined.scenario.path}: "
                reasons = "; ".join(p.removeprefix(prefix) for p in v["refused"])
                print(f"{examined.scenario.name}/{v['variant']}: failed: not run: {reasons}",
                      file=sys.stderr)
                continue
            checks = v.get("checks", [])
            bad = [f"{c['check']} (worst {c['worst']:.3g})" for c in checks if not c["passed"]]
            failures += bool(bad) or not v["as_expected"]
            state = v["status"] if v["status"] == "ok" else f"failed: {v['message'][:200]}"
            if v["expect_failure"] is not None:
                state += (" (as the scene expects)" if v["as_expected"] else
                          f" (the scene expects a failure naming {v['expect_failure']!r})")
            if bad:  # a run that went to its end but missed a check is no "ok"
                state = ("ran to the end" if v["status"] == "ok" else state) + \
                    "; check failed: " + "; ".join(bad)
            line = f"{examined.scenario.name}/{v['variant']}: {state} (CPU {v['cpu_time']:.2f} s)"
            print(line, file=sys.stdout if v["as_expected"] and not bad else sys.stderr)
    if failures:
        print(f"cvfmu run: {failures} variant(s) failed or missed a check", file=sys.stderr)
    return 1 if failures else 0


def _study(args) -> int:
    import json

    from .scenes import study

    if args.regenerate:
        for path in args.scenarios:
            row = json.loads(open(path).read())
            if row.get("chain"):  # a chain's run (cvfmu tune CHAIN.ssp)
                from .chains import tune as runner
            else:
                runner = study
            again = runner.run_point(row, f"{args.results}/study/references")
            print(json.dumps(study.table_rows([again])[0]))  # study.csv's columns
        return 0
    failures = 0
    for path in args.scenarios:
        try:
            rows = study.run_study(path, args.results, args.fmus, workers=args.workers,
                                   scheduler=args.scheduler, progress=not args.quiet)
        except ScenarioError as exc:
            for line in exc.problems:
                print(line, file=sys.stderr)
            return 2
        failed = [r for r in rows if r.get("status") != "ok"]
        print(f"{path}: {len(rows)} points ({len(failed)} failed) -> "
              f"{args.results}/study/{rows[0]['scene']}/")
        for r in failed:
            v = r["start_values"]
            print(f"{path}: point {v.get('method')}/{v.get('integrator')}/rtol {v.get('rtol')} "
                  f"failed: {str(r.get('message'))[:200]}", file=sys.stderr)
        failures += len(failed)
    return 1 if failures else 0


def _names(text):
    return [x.strip() for x in text.split(",") if x.strip()] if text else None


def _numbers(text):
    """A comma list of numbers; a word that is not one is kept, for the check to name."""
    def number(x):
        try:
            return float(x)
        except ValueError:
            return x
    return [number(x) for x in _names(text)] if text else None


def _tune(args) -> int:
    from .scenes import tune

    failures = 0
    space = {"methods": _names(args.methods), "integrators": _names(args.integrators),
             "rtols": _numbers(args.rtols)}
    for path in args.scenarios:
        options = dict(cost_kind=args.cost, repeats=args.repeats, workers=args.workers,
                       scheduler=args.scheduler, space=space, progress=not args.quiet)
        try:
            if str(path).endswith(".ssp"):
                from .chains import tune as chain_tune

                summary = chain_tune.run_chain_tune(
                    path, args.component, args.target, args.results, compare=args.compare,
                    stop=args.stop, step=args.step, **options)
            elif args.component or args.compare or args.stop or args.step:
                print(f"{path}: --component, --compare, --stop and --step are for a chain "
                      f"(.ssp); a scene's tuning takes its times from the scene",
                      file=sys.stderr)
                return 2
            else:
                summary = tune.run_tune(path, args.results, args.fmus, targets=args.target,
                                        **options)
        except ScenarioError as exc:
            for line in exc.problems:
                print(line, file=sys.stderr)
            return 2
        lines = tune.describe(summary)
        pick = summary.get("pick")
        proved = pick is not None and pick["proof"]["meets"] and (
            isinstance(pick["looser"], str) or bool(pick["looser"]["misses"]))
        print("\n".join(lines), file=sys.stdout if proved else sys.stderr)
        print(f"-> {args.results}/tune/{summary['scene']}/")
        failures += not proved
    return 1 if failures else 0


def _host_env(args) -> int:
    from .fmi.host_env import shell_lines

    print(shell_lines())
    return 0


def _report(args) -> int:
    from .scenes.report import write_report

    print(f"wrote {write_report(args.results)}")
    return 0


@dataclasses.dataclass(frozen=True)
class Argument:
    """One argument of a command: what ``add_argument`` takes."""
    flags: tuple[str, ...]
    options: dict


def arg(*flags: str, **options) -> Argument:
    return Argument(flags, options)


@dataclasses.dataclass(frozen=True)
class Command:
    """A subcommand: its name, its help line, its arguments (in their order) and the function
    that runs it (``func(args) -> exit status``)."""
    name: str
    help: str
    func: Callable[[argparse.Namespace], int]
    arguments: tuple[Argument, ...] = ()


FMUS = arg("--fmus", default="fmus", help="folder of built FMUs (default fmus; fmus/native for "
           "the native ones)")
QUIET = arg("--quiet", action="store_true", help="no progress (a bar on a terminal, else a "
            "line per finished run)")
SCENES_OR_CHAINS = arg("scenarios", nargs="+", help="TOML scenario files, or .ssp chains")


def point_runner_options(label: str, folder: str) -> tuple[Argument, ...]:
    """The options of a command that runs many points of a scene (study, tune): where the FMUs
    are, where the results go, and the processes or the Dask cluster that run them."""
    return (FMUS,
            arg("--results", default="results", help=f"output folder: {label} goes to "
                f"RESULTS/{folder}/<scene>/ (default results)"),
            arg("--workers", type=int, default=None, help="processes (default: cores)"),
            arg("--scheduler", default=None, help="a Dask scheduler address to run on"))


COMMANDS = (
    Command("build", "build the built-in FMUs (FourBar, Tricycle, Beam, SpeedController, "
            "PathDriver), or FMUs of model files", _build, (
        arg("models", nargs="*", help="symbolic model files (*.py defining `model`); each "
            "becomes <ModelName>.fmu in --dest (default: the current folder)"),
        arg("--dest", default=None, help="where the .fmu files go (default: fmus/ for the "
            "built-in FMUs, fmus/fmi3/ with --fmi 3)"),
        arg("--fmi", type=int, default=2, choices=(2, 3),
            help="FMI version: 2 (pythonfmu) or 3 (pythonfmu3); default 2"),
        arg("--native", action="store_true", help="build native FMUs of the model files: their "
            "equations as C and the C runtime, no Python inside (FMI 2.0, or 3.0 with --fmi 3; "
            "needs a C compiler and cmake; default --dest fmus/native)"),
        arg("--platforms", default="linux64", help="with --native: the binaries the FMU "
            "carries, comma-separated: linux64 (the host's compiler), win64 (cross-compiled "
            "with MinGW-w64); default linux64"),
        arg("--name", default=None, help="with --native and one model file: the FMU's model "
            "name instead of the model's (models/fourbar.py --name FourBar stands in for the "
            "built-in FourBar, whose variables it has)"),
        arg("--verbose", action="store_true", help="with --native: show the compiler's and "
            "CMake's log (without it, one line per FMU; a failed build shows the log in full)"),
        arg("--cross-check", default=None, metavar="DIR",
            help="also write the FMI cross-check files of every FMU under DIR"),
        arg("--chains", default="scenarios/chains", help="folder of chain sources "
            "(*/SystemStructure.ssd) to pack into .ssp archives with the FMUs (default "
            "scenarios/chains; '' to skip)"))),
    Command("run", "run scenario files through fmpy", _run, (
        SCENES_OR_CHAINS, FMUS,
        arg("--results", default="results", help="output folder (default results)"),
        QUIET,
        arg("--engine", default="fmpy", help="for .ssp chains: fmpy, libcosim, ecos, a "
            "comma-separated list of them, or all (default fmpy)"),
        arg("--step", type=float, default=None, help="for .ssp chains: the communication step "
            "[s] (default: the SSD's baseStepSize)"),
        arg("--stop", type=float, default=None, help="for .ssp chains: the stop time [s] "
            "(default: the SSD's DefaultExperiment)"))),
    Command("validate", "check scenario files; exit code = number of problems", _validate,
            (SCENES_OR_CHAINS, FMUS)),
    Command("study", "work-precision study of a scene: methods x integrators x tolerances, in "
            "parallel, resumable", _study, (
        arg("scenarios", nargs="+", help="TOML scenario files (with a [study] table), or row "
            "files with --regenerate"),
        *point_runner_options("the study", "study"),
        arg("--regenerate", action="store_true", help="run row files again"),
        QUIET)),
    Command("tune", "the cheapest method, integrator and tolerance that meet a scene's "
            "targets, proved in a fresh process", _tune, (
        arg("scenarios", nargs="+", help="TOML scenario files (targets in a [tune] table, or "
            "--target), or .ssp chains (with --component and --target)"),
        arg("--target", action="append", default=None, metavar="NAME<=VALUE",
            help="a bound on a measure of study.csv (err_KE<=1e-8, max_abs_V<=1e-10, "
                 "mescd>=8); repeat for several; replaces the [tune] table's targets"),
        arg("--cost", choices=("cpu", "rhs"), default="cpu", help="what a setting costs: cpu "
            "(median CPU time of --repeats runs) or rhs (right-hand-side evaluations, "
            "noise-free); default cpu"),
        arg("--repeats", type=int, default=3, help="with --cost cpu: runs per candidate pick "
            "whose median is its cost (default 3)"),
        *point_runner_options("the tuning", "tune"),
        arg("--methods", default=None, metavar="A,B", help="the methods searched (default: "
            "the [tune] table's, else the FMU's choices)"),
        arg("--integrators", default=None, metavar="A,B", help="the integrators searched "
            "(default: the [tune] table's, else the FMU's choices)"),
        arg("--rtols", default=None, metavar="LOOSEST,TIGHTEST", help="the tolerance range "
            "(default: the [tune] table's, else 1e-4,1e-13)"),
        arg("--component", default=None, help="for a chain: the component tuned"),
        arg("--compare", action="append", default=None, metavar="ELEMENT.VARIABLE",
            help="for a chain: a signal whose reference_error the targets bound (repeat for "
                 "several; default: every connected output)"),
        arg("--stop", type=float, default=None, help="for a chain: the stop time (default: "
            "the .ssp's)"),
        arg("--step", type=float, default=None, help="for a chain: the communication step "
            "(default: the .ssp's)"),
        QUIET)),
    Command("host-env", "print the environment a C/C++ host needs to load cvfmu's FMUs "
            "(eval \"$(cvfmu host-env)\")", _host_env),
    Command("report", "write results/report.md from the run summaries", _report, (
        arg("--results", default="results", help="the folder the scenes were run into "
            "(default results); the report goes to RESULTS/report.md"),)),
)


def make_parser() -> argparse.ArgumentParser:
    """The command line's parser: every command of :data:`COMMANDS` with its arguments."""
    from .version import __version__

    parser = argparse.ArgumentParser(prog="cvfmu", description=__doc__)
    parser.add_argument("--version", action="version", version=f"cvfmu {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        p = sub.add_parser(command.name, help=command.help)
        for argument in command.arguments:
            p.add_argument(*argument.flags, **argument.options)
        p.set_defaults(func=command.func)
    return parser


def main(argv=None) -> int:
    args = make_parser().parse_args(argv)
    try:
        return args.func(args)
    except (OSError, ValueError, CvfmuError) as exc:  # OSError: a file or folder the
        print(f"cvfmu {args.command}: {exc}", file=sys.stderr)  # system refuses, named
        return 2


if __name__ == "__main__":
    sys.exit(main())
