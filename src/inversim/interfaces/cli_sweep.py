"""Command-line glue for the design-sensitivity layer: ``sweep``, ``sensitivity``, ``flock``.

The main ``inversim`` command calls :func:`register` with its ``argparse`` subparsers; each
subcommand stores its handler as ``func`` (call ``args.func(args)``; it returns the exit
status).  Every handler takes an ``evaluator=`` keyword so that tests (and other front ends)
can inject a model; by default the inverter model is loaded from the design file with
``inversim.analysis.metrics.InversionEvaluator.from_file(design, {})``.

Examples
--------
::

    inversim sweep design.toml --vary e_x=100mm:130mm:16 --vary v_g=0.3:0.6:8 --out out/sweep
    inversim sweep --vary k_p=normal(4.68kN/m,0.2kN/m) --vary e_x=100mm:130mm \\
        --sample lhs --n 200 --seed 1 --out out/lhs
    inversim sensitivity design.toml --param e_x --param v_g --out out/local
    inversim sensitivity --param e_x=100mm:130mm --param v_g=0.3:0.6 --sobol --n 256 --out out/sobol
    inversim flock design.toml --n 500 --mean-weight 2.2kg --cv 0.08 \\
        --threshold hip_force_peak=50N --out out/flock

Each command writes its tables and figures (``figures/``) into ``--out``, prints a short
summary, and can be interrupted with Ctrl-C and resumed by running it again.  Every argument
is checked before the first run, and ``--out`` is created only then; an ``--out`` holding the
outputs of ``inversim run`` is refused (``--overwrite`` writes next to them).  Exit status: 0
done (some runs may have failed; they are listed), 1 every run failed (or a run the analysis
cannot do without, such as the base run of local sensitivity), 2 bad input or an analysis
that cannot be done, 130 interrupted.
"""

from __future__ import annotations

import argparse
import functools
import re
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["register", "cmd_sweep", "cmd_sensitivity", "cmd_flock", "load_evaluator", "main"]

_MAX_FIGURES = 12

# the library's argument names in its messages -> the options a CLI user typed
_OPTIONS = {
    "sweep": {"n": "--n", "seed": "--seed", "chunk_size": "--chunk-size", "workers": "--workers"},
    "sensitivity": {
        "n": "--n",
        "seed": "--seed",
        "workers": "--workers",
        "rel": "--range-rel",
        "rel_step": "--rel-step",
        "trajectories": "--trajectories",
        "levels": "--levels",
    },
    "flock": {
        "n": "--n",
        "seed": "--seed",
        "workers": "--workers",
        "mean_live_weight": "--mean-weight",
        "cv": "--cv",
        "length_exponent": "--length-exponent",
        "length_cv": "--length-cv",
        "reference_weight": "--reference-weight",
        "sexes": "--sex",
    },
}

# what `inversim run` writes: a sweep, sensitivity or flock must not mix its files with them
_RUN_OUTPUTS = ("summary.json", "timeseries.parquet", "timeseries.csv", "events.txt")


class CLIError(Exception):
    """A user error: printed without a traceback, exit status 2."""


def load_evaluator(design: str | None) -> Any:
    """The inverter model as an evaluator, from a design file (or the defaults if ``None``).

    Raises
    ------
    CLIError
        If the model's evaluator is not installed yet, or the design file is missing.
    """
    if design is not None and not Path(design).is_file():
        raise CLIError(f"design file {design!r} not found")
    try:
        from inversim.analysis.metrics import InversionEvaluator
    except ImportError as exc:
        if getattr(exc, "name", None) == "inversim.analysis.metrics" or "InversionEvaluator" in str(
            exc
        ):
            raise CLIError(
                "the inverter model's evaluator (inversim.analysis.metrics.InversionEvaluator) "
                "is not available in this installation yet; the sweep/sensitivity/flock commands "
                "need it to run the model"
            ) from exc
        raise CLIError(f"loading the inverter model failed: {type(exc).__name__}: {exc}") from exc
    return InversionEvaluator.from_file(design, {})


# ---------------------------------------------------------------------------------------------
# parser


def _common(p: argparse.ArgumentParser, parallel: bool = True) -> None:
    p.add_argument(
        "design",
        nargs="?",
        default=None,
        help="design file (TOML); the model's defaults when omitted",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a parameter for every run, e.g. --set k_p=4.68kN/m",
    )
    p.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="output directory (tables, figures; rerun to resume)",
    )
    if parallel:
        p.add_argument(
            "--workers",
            type=int,
            default=None,
            metavar="N",
            help="local worker processes (default: every core; 1 = in-process)",
        )
        p.add_argument(
            "--scheduler",
            default=None,
            metavar="tcp://HOST:PORT",
            help="run on an existing Dask cluster instead of local processes",
        )
    p.add_argument(
        "--metric",
        action="append",
        default=None,
        metavar="NAME",
        help="metric(s) to analyse and plot (default: all numeric metrics)",
    )
    p.add_argument(
        "--progress",
        choices=("auto", "always", "never"),
        default="auto",
        help="progress bar on stderr (auto: when it is a terminal)",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace a different earlier run in --out instead of stopping",
    )
    p.add_argument("--no-figures", action="store_true", help="write tables only")


def register(subparsers: Any) -> None:
    """Add the ``sweep``, ``sensitivity`` and ``flock`` subcommands to ``subparsers``.

    Parameters
    ----------
    subparsers
        The object returned by :meth:`argparse.ArgumentParser.add_subparsers`.
    """
    fmt = argparse.RawDescriptionHelpFormatter
    p = subparsers.add_parser(
        "sweep",
        help="run a parameter sweep (grid or sample)",
        formatter_class=fmt,
        description="Run the model over a grid or a random/LHS sample of parameters.\n\n"
        "--vary forms: NAME=START:STOP:COUNT, NAME=V1,V2,..., NAME=START:STOP (a range, for\n"
        "sampling), NAME=normal(MEAN,SD), uniform(LO,HI), lognormal(MEDIAN,CV); values take\n"
        "units, e.g. e_x=100mm:130mm:16 or k_p=normal(4.68kN/m,0.2kN/m).",
    )
    _common(p)
    p.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="NAME=VALUES",
        help="a parameter to vary (repeat for more)",
    )
    p.add_argument(
        "--sample",
        choices=("lhs", "random"),
        default=None,
        help="sample instead of a full grid (ranges are sampled uniformly)",
    )
    p.add_argument(
        "--n", type=int, default=None, help="number of sampled runs (implies --sample lhs)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the sample (default 0)")
    p.add_argument(
        "--chunk-size",
        type=int,
        default=None,
        metavar="RUNS",
        help="runs per task (default: automatic)",
    )
    p.set_defaults(func=cmd_sweep)

    p = subparsers.add_parser(
        "sensitivity",
        help="local or global (Morris, Sobol) sensitivity",
        formatter_class=fmt,
        description="Local sensitivities S = dy/dp * p/y by central differences with step\n"
        "halving (default), or global screening: --morris (elementary effects) or --sobol\n"
        "(first-order and total indices).  Global methods take ranges --param NAME=LO:HI;\n"
        "without one the range is the base value +/- --range-rel.",
    )
    _common(p)
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME[=LO:HI]",
        help="a parameter to study (repeat for more)",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument("--morris", action="store_true", help="Morris elementary-effects screening")
    g.add_argument("--sobol", action="store_true", help="Sobol indices (Saltelli sampling)")
    p.add_argument(
        "--rel-step", type=float, default=1e-2, help="local: relative step (default 0.01)"
    )
    p.add_argument(
        "--range-rel",
        type=float,
        default=0.1,
        help="global: default range base*(1 +/- REL) (default 0.1)",
    )
    p.add_argument("--trajectories", type=int, default=10, help="Morris trajectories (default 10)")
    p.add_argument("--levels", type=int, default=4, help="Morris grid levels (default 4)")
    p.add_argument(
        "--n", type=int, default=256, help="Sobol base sample size, a power of 2 (default 256)"
    )
    p.add_argument("--second-order", action="store_true", help="Sobol: also pairwise indices S2")
    p.add_argument("--seed", type=int, default=0, help="seed of the global sample (default 0)")
    p.set_defaults(func=cmd_sensitivity)

    p = subparsers.add_parser(
        "flock",
        help="Monte Carlo over a flock of birds of different sizes",
        formatter_class=fmt,
        description="Draw birds (live weight normal with --mean-weight and --cv, or a mixture of\n"
        "--sex components), scale the body parameters from the paper's bird (masses ~ W,\n"
        "leg lengths ~ W^0.4, body ~ W^(1/3)), run them all and report percentiles, the share\n"
        "over each --threshold and the share not inverting cleanly.",
    )
    _common(p)
    p.add_argument("--n", type=int, default=500, help="number of birds (default 500)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--mean-weight", default=None, metavar="W", help="mean live weight, e.g. 2.2kg")
    p.add_argument(
        "--cv", default=None, help="coefficient of variation of live weight, e.g. 0.08 or 8%%"
    )
    p.add_argument(
        "--sex",
        action="append",
        default=[],
        metavar="LABEL:SHARE:MEAN:CV",
        help="mixture component, e.g. --sex female:0.5:1.8kg:0.08 --sex male:0.5:2.1kg:0.08",
    )
    p.add_argument(
        "--length-exponent",
        type=float,
        default=0.4,
        help="leg length ~ weight^EXP (default 0.4, Cock)",
    )
    p.add_argument(
        "--length-cv",
        type=float,
        default=0.0,
        help="extra individual CV of every length (default 0)",
    )
    p.add_argument(
        "--reference-weight",
        default=None,
        metavar="W",
        help="weight of the paper's bird (default 1.81kg = its model's total mass)",
    )
    p.add_argument(
        "--threshold",
        action="append",
        default=[],
        metavar="METRIC=LIMIT",
        help="report the share of birds over LIMIT, e.g. hip_force_peak=50N",
    )
    p.set_defaults(func=cmd_flock)


def main(argv: Sequence[str] | None = None, evaluator: Any = None) -> int:
    """Stand-alone entry point: ``python -m inversim.interfaces.cli_sweep sweep ...``.

    Parameters
    ----------
    argv
        Command-line arguments (default ``sys.argv[1:]``).
    evaluator
        A model to use instead of the inverter model (tests, other front ends).

    Returns
    -------
    int
        Exit status.
    """
    parser = argparse.ArgumentParser(prog="inversim")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(argv)
    return args.func(args, evaluator=evaluator)


# ---------------------------------------------------------------------------------------------
# helpers


def _progress(args: argparse.Namespace) -> bool | str:
    return {"auto": True, "always": "always", "never": False}[args.progress]


def _option_message(command: str, message: str) -> str:
    """``message`` with a leading library argument name (``rel must be ...``) replaced by
    the command's option (``--range-rel must be ...``)."""
    for arg, option in _OPTIONS.get(command, {}).items():
        m = re.match(rf"{re.escape(arg)}(?![\w-])", message)
        if m:
            return option + message[m.end() :]
    return message


def _guard(func):
    """Turn user errors into a message and exit status 2, failed analyses into status 1,
    Ctrl-C into status 130: no traceback reaches the user."""

    def wrapper(args: argparse.Namespace, *, evaluator: Any = None) -> int:
        name = getattr(args, "command", None) or func.__name__.removeprefix("cmd_")

        def show(message, category, *_args, **_kwargs) -> None:
            print(f"inversim {name}: warning: {message}", file=sys.stderr)

        try:
            with warnings.catch_warnings():
                warnings.showwarning = show  # a line for the user, not a source location
                return func(args, evaluator=evaluator)
        except CLIError as exc:
            print(f"inversim {name}: error: {exc}", file=sys.stderr)
            return 2
        except (ValueError, OSError) as exc:
            print(f"inversim {name}: error: {_option_message(name, str(exc))}", file=sys.stderr)
            return 2
        except RuntimeError as exc:  # the runs failed (e.g. the base run, every run)
            print(f"inversim {name}: error: {exc}", file=sys.stderr)
            return 1
        except Exception as exc:  # a bug: still a message, not a traceback
            print(f"inversim {name}: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print(
                f"\ninversim {name}: interrupted; finished runs are kept in {args.out} - run the "
                f"same command again to resume",
                file=sys.stderr,
            )
            return 130

    wrapper.__name__ = func.__name__
    wrapper.__doc__ = func.__doc__
    wrapper.__wrapped__ = func
    return wrapper


def _setup(args: argparse.Namespace, evaluator: Any) -> tuple[Any, dict[str, float], Path]:
    from inversim.analysis.sweep import parse_set

    ev = evaluator if evaluator is not None else load_evaluator(args.design)
    base: dict[str, float] = {}
    for text in args.set:
        name, value = parse_set(text, ev)
        base[name] = value
    return ev, base, Path(args.out)  # created by the runs, once every argument is checked


def _check_out(out: Path, overwrite: bool) -> None:
    """Refuse an ``--out`` that is a file or holds an ``inversim run``'s outputs."""
    if out.exists() and not out.is_dir():
        raise CLIError(f"--out {out}: exists and is not a directory")
    found = [f for f in _RUN_OUTPUTS if (out / f).is_file()]
    if found and not overwrite:
        raise CLIError(
            f"--out {out} holds the outputs of an `inversim run` ({', '.join(found)}); use "
            f"another directory, or --overwrite to write next to them"
        )


def _check_metric_option(args: argparse.Namespace, ev: Any, numeric: bool = True) -> None:
    """``--metric`` names checked before any run, when the model declares its metrics."""
    from inversim.analysis.evaluator import check_metrics

    try:
        check_metrics(ev, args.metric, numeric=numeric)
    except ValueError as exc:
        raise CLIError(f"--metric: {exc}") from None


def _all_failed(name: str, n_runs: int, where: Path) -> int:
    print(
        f"inversim {name}: error: all {n_runs} runs failed (their errors are listed above and "
        f"in {where})",
        file=sys.stderr,
    )
    return 1


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(name)).strip("_") or "metric"


def _figure(path: Path, make, written: list[Path]) -> None:
    """Make and save one figure; a plotting problem is reported, not fatal."""
    try:
        make(path=path)
        written.append(path)
    except Exception as exc:
        print(f"  (figure {path.name} skipped: {type(exc).__name__}: {exc})", file=sys.stderr)


def _metrics_for(args: argparse.Namespace, available: Sequence[str]) -> list[str]:
    if args.metric:
        unknown = [m for m in args.metric if m not in available]
        if unknown:
            raise CLIError(
                f"--metric: unknown metric(s) {', '.join(unknown)}; numeric metrics: "
                f"{', '.join(available)}"
            )
        return list(args.metric)
    return list(available)


def _figure_metrics(
    ev: Any, requested: Sequence[str] | None, available: Sequence[str],
    has_values: Callable[[str], bool], first: Sequence[str] = (), limit: int = 0,
) -> list[str]:
    """The metrics that get a figure: every one asked for with --metric; otherwise at most
    ``limit`` (default ``_MAX_FIGURES``), ``first`` (e.g. a flock's thresholds) and the evaluator's
    ``key_metrics`` (the inverter's joint loads) before the rest, leaving out those with
    no value in any run (an event that never happened); says what was left out."""
    if requested:
        return list(requested)
    order = [*first, *getattr(ev, "key_metrics", ()), *available]
    candidates = [m for m in dict.fromkeys(order) if m in available]
    empty = [m for m in candidates if not has_values(m)]
    chosen = [m for m in candidates if m not in empty][:limit or _MAX_FIGURES]
    left = [m for m in candidates if m not in chosen and m not in empty]
    if empty:
        print(f"  no figure for {', '.join(empty)}: no value in any run")
    if left:
        print(f"  figures for {len(chosen)} of {len(chosen) + len(left)} metrics; "
              f"--metric NAME draws others ({', '.join(left[:4])}{', ...' if len(left) > 4 else ''})")
    return chosen


def _metric_rows_have_values(df: Any, column: str) -> Callable[[str], bool]:
    """For :func:`_figure_metrics`: whether an analysis table (a row per metric and
    parameter) holds a finite ``column`` for a metric."""
    import numpy as np

    def has_values(m: str) -> bool:
        return bool(np.isfinite(df.loc[df["metric"] == m, column].to_numpy(dtype=float)).any())

    return has_values


def _print_files(out: Path, files: Sequence[Path]) -> None:
    if files:
        shown = ", ".join(str(f.relative_to(out)) for f in files[:8])
        more = f" and {len(files) - 8} more" if len(files) > 8 else ""
        print(f"  wrote {shown}{more} in {out}")


# ---------------------------------------------------------------------------------------------
# commands


@_guard
def cmd_sweep(args: argparse.Namespace, *, evaluator: Any = None) -> int:
    """``inversim sweep``: run a grid or sample and write results + figures into ``--out``.

    Parameters
    ----------
    args
        Parsed arguments of the subcommand (see :func:`register`).
    evaluator
        The model to use instead of loading the inverter model from ``args.design``.

    Returns
    -------
    int
        Exit status: 0 ok, 1 every run failed, 2 user error, 130 interrupted.
    """
    from inversim.analysis.sweep import parse_vary, run_sweep, spec_from_vary

    ev, base, out = _setup(args, evaluator)
    if not args.vary:
        raise CLIError("give at least one --vary NAME=VALUES (e.g. --vary e_x=100mm:130mm:16)")
    varies = [parse_vary(v, ev) for v in args.vary]
    sample = args.sample or ("lhs" if args.n is not None else None)
    spec, constants = spec_from_vary(varies, sample, args.n, args.seed if sample else None)
    base.update(constants)
    _check_metric_option(args, ev)
    _check_out(out, args.overwrite)
    res = run_sweep(
        ev,
        spec,
        out_dir=out,
        workers=args.workers,
        scheduler=args.scheduler,
        chunk_size=args.chunk_size,
        progress=_progress(args),
        base=base,
        overwrite=args.overwrite,
    )
    if res.n_failed == res.n_runs:
        print(res.summary(metrics=args.metric))
        return _all_failed("sweep", res.n_runs, out / "results.csv")
    metrics = _metrics_for(args, res.numeric_metrics())
    print(res.summary(metrics=args.metric))
    files: list[Path] = []
    if not args.no_figures and metrics:
        import numpy as np
        import pandas as pd

        ok = res.table["ok"].to_numpy(dtype=bool)

        def has_values(m):
            return bool(np.isfinite(pd.to_numeric(res.table[m], errors="coerce")[ok]).any())

        shown = _figure_metrics(ev, args.metric, metrics, has_values)
        _sweep_figures(res, shown, out / "figures", files)
    _print_files(out, [out / "results.parquet", out / "results.csv", *files])
    return 0


def _sweep_figures(res: Any, metrics: Sequence[str], figdir: Path, files: list[Path]) -> None:
    """1 axis: metric vs parameter; 2 axes: heatmap (+ lines); otherwise one panel per input."""
    from inversim.analysis.sweep import Grid
    from inversim.interfaces.plots import sensitivity as plots

    spec, table, units = res.spec, res.table, res.units
    grid_axes = len(spec.axes) if isinstance(spec, Grid) else 0
    ds = res.to_xarray() if grid_axes == 2 else None
    for m in metrics:
        name = _slug(m)
        if grid_axes == 1:
            p = spec.names[0]
            _figure(
                figdir / f"{name}-vs-{_slug(p)}.png",
                lambda path, m=m, p=p: plots.plot_metric_vs_parameter(
                    table, p, m, units=units, path=path
                ),
                files,
            )
        elif grid_axes == 2:
            y_ax, x_ax = spec.names
            _figure(
                figdir / f"{name}-heatmap.png",
                lambda path, m=m, x=x_ax, y=y_ax: plots.plot_heatmap(
                    ds, m, x=x, y=y, units=units, path=path
                ),
                files,
            )
            if spec.axes[y_ax].size <= 8:
                _figure(
                    figdir / f"{name}-vs-{_slug(x_ax)}.png",
                    lambda path, m=m, x=x_ax, y=y_ax: plots.plot_metric_vs_parameter(
                        table, x, m, group_by=y, units=units, path=path
                    ),
                    files,
                )
        else:
            _figure(
                figdir / f"{name}-panels.png",
                lambda path, m=m: plots.plot_metric_panels(
                    table, spec.names, m, units=units, path=path
                ),
                files,
            )


@_guard
def cmd_sensitivity(args: argparse.Namespace, *, evaluator: Any = None) -> int:
    """``inversim sensitivity``: local (default), ``--morris`` or ``--sobol``.

    Parameters
    ----------
    args
        Parsed arguments of the subcommand (see :func:`register`).
    evaluator
        The model to use instead of loading the inverter model from ``args.design``.

    Returns
    -------
    int
        Exit status: 0 ok, 1 the runs failed, 2 user error or no metric can be analysed,
        130 interrupted.
    """
    import pandas as pd

    from inversim.analysis import sensitivity as sa
    from inversim.analysis.sweep import atomic_write, parse_bounds

    ev, base, out = _setup(args, evaluator)
    if not args.param:
        raise CLIError("give at least one --param NAME (or NAME=LO:HI for --morris/--sobol)")
    parsed = [parse_bounds(t, ev) for t in args.param]
    names = [n for n, _ in parsed]
    local = not (args.morris or args.sobol)
    _check_metric_option(args, ev, numeric=not local)  # local: categorical metrics too
    _check_out(out, args.overwrite)
    runs_dir = out / "runs"
    files: list[Path] = []

    def write_table(df: pd.DataFrame, stem: str) -> None:
        atomic_write(out / f"{stem}.csv", lambda p: df.to_csv(p, index=False))
        files.append(out / f"{stem}.csv")

    if local:
        ranged = [n for n, b in parsed if b is not None]
        if ranged:
            raise CLIError(
                f"ranges ({', '.join(ranged)}) are for --morris/--sobol; "
                f"local sensitivity takes --param NAME"
            )
        df = sa.local_sensitivity(
            ev,
            names,
            base=base,
            rel_step=args.rel_step,
            metrics=args.metric,
            workers=args.workers if args.workers is not None else 1,
            scheduler=args.scheduler,
            out_dir=runs_dir,
            progress=_progress(args),
        )
        write_table(df, "local_sensitivity")
        _print_local(df)
        if not args.no_figures:
            from inversim.interfaces.plots import sensitivity as plots

            numeric = list(df[df["kind"] != "categorical"]["metric"].unique())
            has_values = _metric_rows_have_values(df, "sensitivity")
            for m in _figure_metrics(ev, args.metric, numeric, has_values):
                _figure(
                    out / "figures" / f"tornado-{_slug(m)}.png",
                    lambda path, m=m: plots.plot_tornado(df, m, path=path),
                    files,
                )
        _print_files(out, files)
        return 0

    bounds = {}
    defaults = (
        sa.default_bounds(ev, [n for n, b in parsed if b is None], args.range_rel, base)
        if any(b is None for _, b in parsed)
        else {}
    )
    for n, b in parsed:
        bounds[n] = b if b is not None else defaults[n]
    for n in bounds:
        base.pop(n, None)
    common = dict(
        base=base,
        workers=args.workers,
        scheduler=args.scheduler,
        out_dir=runs_dir,
        progress=_progress(args),
        metrics=args.metric,
        seed=args.seed,
    )
    if args.morris:
        df = sa.morris(ev, bounds, trajectories=args.trajectories, levels=args.levels, **common)
        write_table(df, "morris")
        kind = "morris"
    else:
        df = sa.sobol(ev, bounds, args.n, calc_second_order=args.second_order, **common)
        write_table(df, "sobol")
        if args.second_order:
            write_table(pd.DataFrame(df.attrs.get("second_order", [])), "sobol_second_order")
        kind = "sobol"
    _print_global(df, kind, bounds)
    if not args.no_figures:
        from inversim.analysis.evaluator import evaluator_units
        from inversim.interfaces.plots import sensitivity as plots

        units = evaluator_units(ev)
        has_values = _metric_rows_have_values(df, "mu_star" if kind == "morris" else "ST")
        for m in _figure_metrics(ev, args.metric, list(df["metric"].unique()), has_values):
            if kind == "morris":
                make = functools.partial(plots.plot_morris, df, m, units=units)
            else:
                make = functools.partial(plots.plot_sobol, df, m)
            _figure(out / "figures" / f"{kind}-{_slug(m)}.png", make, files)
    _print_files(out, files)
    return 0


def _print_local(df) -> None:
    print(
        f"local sensitivity of {df['metric'].nunique()} metrics to "
        f"{df['parameter'].nunique()} parameters (S = dy/dp * p/y)"
    )
    for m, g in df.groupby("metric", sort=False):
        g = g[g["kind"] != "categorical"]
        if g.empty:
            continue
        g = g.reindex(g["sensitivity"].abs().sort_values(ascending=False).index).head(6)
        parts = []
        for _, r in g.iterrows():
            tag = " (abs.)" if r["kind"] == "absolute" else ""
            flag = " [flagged]" if r["discontinuous"] else ""
            parts.append(f"{r['parameter']} {r['sensitivity']:+.3g}{tag}{flag}")
        print(f"  {m}: " + ", ".join(parts))
    n_flag = int(df["discontinuous"].sum())
    if n_flag:
        print(f"  {n_flag} result(s) flagged as discontinuous; see the 'reason' column")


def _print_global(df, kind: str, bounds) -> None:
    attrs = df.attrs
    print(
        f"{kind}: {attrs.get('n_runs')} runs over {', '.join(bounds)}; "
        f"{attrs.get('n_failed', 0)} failed"
        + ("" if kind == "morris" else "; S1, ST ± the half-width of their 95 % interval")
    )
    for m, g in df.groupby("metric", sort=False):
        if kind == "morris":
            g = g.sort_values("mu_star", ascending=False)
            parts = [
                f"{r.parameter} mu*={r.mu_star:.3g} (sigma {r.sigma:.3g})" for r in g.itertuples()
            ]
        else:
            g = g.sort_values("ST", ascending=False)
            parts = [f"{r.parameter} S1={r.S1:.2f}±{r.S1_conf:.2f} ST={r.ST:.2f}±{r.ST_conf:.2f}"
                     for r in g.itertuples()]
        print(f"  {m}: " + "; ".join(parts))
    for m, reason in (attrs.get("skipped") or {}).items():
        print(f"  {m}: skipped - {reason}")


@_guard
def cmd_flock(args: argparse.Namespace, *, evaluator: Any = None) -> int:
    """``inversim flock``: Monte Carlo over a flock; tables and figures into ``--out``.

    Parameters
    ----------
    args
        Parsed arguments of the subcommand (see :func:`register`).
    evaluator
        The model to use instead of loading the inverter model from ``args.design``.

    Returns
    -------
    int
        Exit status: 0 ok, 1 every run failed, 2 user error, 130 interrupted.
    """
    from inversim.analysis.evaluator import evaluator_units
    from inversim.analysis.population import Population, SexMixture, parse_threshold, run_flock

    ev, base, out = _setup(args, evaluator)
    if args.sex:
        if args.mean_weight is not None or args.cv is not None:
            raise CLIError("give either --mean-weight and --cv, or --sex components, not both")
        comps = []
        for text in args.sex:
            parts = text.split(":")
            if len(parts) != 4:
                raise CLIError(
                    f"--sex {text!r}: write LABEL:SHARE:MEAN:CV, e.g. male:0.5:2.1kg:0.08"
                )
            comps.append(parts)
        sexes = SexMixture(
            proportions=tuple(c[1] for c in comps),
            means=tuple(c[2] for c in comps),
            cvs=tuple(c[3] for c in comps),
            labels=tuple(c[0] for c in comps),
        )
        pop = Population(
            sexes=sexes,
            length_exponent=args.length_exponent,
            length_cv=args.length_cv,
            reference_weight=args.reference_weight,
        )
    else:
        if args.mean_weight is None or args.cv is None:
            raise CLIError(
                "give --mean-weight and --cv (e.g. --mean-weight 2.2kg --cv 0.08), "
                "or --sex components"
            )
        pop = Population(
            args.mean_weight,
            args.cv,
            length_exponent=args.length_exponent,
            length_cv=args.length_cv,
            reference_weight=args.reference_weight,
        )
    units = evaluator_units(ev)
    thresholds = {}
    for text in args.threshold:
        metric, limit = parse_threshold(text, units)
        if metric in thresholds:
            raise CLIError(f"--threshold {metric}: given more than once")
        thresholds[metric] = limit
    _check_metric_option(args, ev)
    _check_out(out, args.overwrite)
    res = run_flock(
        ev,
        pop,
        args.n,
        args.seed,
        thresholds,
        base=base,
        workers=args.workers,
        scheduler=args.scheduler,
        out_dir=out,
        progress=_progress(args),
        overwrite=args.overwrite,
    )
    if res.n_failed == res.n:
        print(res.summary(metrics=args.metric))
        return _all_failed("flock", res.n, out / "flock.csv")
    metrics = _metrics_for(args, list(res.percentiles.index))
    print(res.summary(metrics=args.metric))
    if not args.no_figures:
        import numpy as np

        def has_values(m):
            return bool(np.isfinite(res.percentiles.loc[m, ["mean", "p50"]]
                                    .to_numpy(dtype=float)).any())

        # a 3 x 3 grid of histograms, the thresholds' metrics first (their limit is drawn)
        metrics = _figure_metrics(ev, args.metric, metrics, has_values, first=list(thresholds),
                                  limit=9)
    files = [out / "flock.csv", out / "percentiles.csv", out / "exceedance.csv"]
    if not args.no_figures:
        from inversim.interfaces.plots import sensitivity as plots

        if metrics:
            _figure(
                out / "figures" / "flock-histograms.png",
                lambda path: plots.plot_flock_histograms(res, metrics, path=path),
                files,
            )
            _figure(
                out / "figures" / "flock-percentiles.png",
                lambda path: plots.plot_flock_percentiles(res, metrics, path=path),
                files,
            )
    _print_files(out, files)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
