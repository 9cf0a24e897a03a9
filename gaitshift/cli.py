"""The ``gaitshift`` command line: thin over the library.

User mistakes (GaitshiftError, bad arguments) print one line and exit with code 2.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

from .errors import GaitshiftError


EMBODIED_MODELS = ("embodied-quadruped", "embodied-biped")


FEEDBACK_CHOICES = ("trunk", "tegotae")
"""= controllers.cpg.FEEDBACK_MODES (spelled here so that --help needs no numba import; tested)."""
SPEED_MEASURES = ("mean", "fastest")
"""= experiments.fit.SPEED_MEASURES (spelled here so that --help needs no mujoco import; tested)."""
RUN_MODELS = ("quadruped", "biped")
REDUCED_MODELS = ("quadruped", "biped", "kik", "reduced-quadruped", "reduced-biped", "reduced-kik")
SWEEP_MODELS = ("reduced-quadruped", "reduced-biped", "reduced-kik") + EMBODIED_MODELS
MAX_SEED = 2**63 - 1
FRAME_SUFFIXES = (".png",)
MIN_SAMPLES = 20
"""Samples of a reduced run's measured window below which no gait can be read (a stride needs several)."""


class UsageError(GaitshiftError):
    """A bad command line (argparse's own checks): printed with a pointer to --help."""

    def __init__(self, prog: str, message: str) -> None:
        super().__init__(message)
        self.prog = prog


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's help ends with its default (unless it says "(default" already, or there is none:
    an off switch, an optional path); choices show as {a,b}."""

    def _get_help_string(self, action: argparse.Action) -> str:
        h = action.help or ""
        d = action.default
        if "(default" in h or d is None or d is False or d == [] or d is argparse.SUPPRESS:
            return h
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *a: Any, **k: Any) -> None:
        k.setdefault("formatter_class", _Formatter)
        super().__init__(*a, **k)

    def error(self, message: str) -> None:  # one line, exit 2 (argparse would print usage too)
        raise UsageError(self.prog, message)


def _value(text: str) -> Any:
    try:
        v = float(text)
    except ValueError:
        return text
    return v


def _settings(pairs: Sequence[str], *, text: bool = False) -> dict[str, Any]:
    """--set NAME=VALUE pairs: numbers where the text is one (the reduced models' parameters are
    all numbers), or with ``text`` the text itself (for ``_episode_settings``)."""
    out = {}
    for pair in pairs:
        if "=" not in pair:
            raise GaitshiftError(f"--set expects NAME=VALUE, got {pair!r}")
        k, v = pair.split("=", 1)
        k = k.strip()
        if not k:
            raise GaitshiftError(f"--set expects NAME=VALUE, got {pair!r} (no name)")
        val = v.strip() if text else _value(v.strip())
        if isinstance(val, float) and not math.isfinite(val):
            raise GaitshiftError(f"--set {k}: the value must be finite, got {v.strip()!r}")
        if k in out:  # the last would win silently
            raise GaitshiftError(f"--set {k} is given twice ({out[k]!r} and {val!r}); give it once")
        out[k] = val
    return out


def _episode_settings(pairs: Sequence[str], decided: dict[str, str] | None = None) -> dict[str, Any]:
    """--set for a body: each value converted by its EpisodeConfig field's type (bool, int, float,
    choice), one-line errors for an unknown name or a value of the wrong type; names that another
    option decides (``decided``) are refused first, whatever their value."""
    from .experiments.episode import parse_settings
    texts = _settings(pairs, text=True)
    _refuse_set(texts, decided or {})
    return parse_settings(texts)


def _refuse_set(values: dict[str, Any], names: dict[str, str]) -> None:
    """--set names that another option decides (they would be ignored or collide)."""
    for k, use in names.items():
        if k in values:
            raise GaitshiftError(f"--set {k}=... is decided by {use}; use that instead")


def _number(name: str, *, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
            integer: bool = False):
    """An argparse type: a finite number (whole, with ``integer``) in [lo, hi] (lo excluded with
    ``lo_open``); the message names the option and the allowed range."""
    def fmt(x: float) -> str:
        return str(int(x)) if integer else f"{x:g}"
    if lo is not None and hi is not None and not lo_open:
        rng = f"from {fmt(lo)} to {fmt(hi)}"
    else:
        rng = " and ".join(x for x in (
            (f"> {fmt(lo)}" if lo_open else f">= {fmt(lo)}") if lo is not None else "",
            f"<= {fmt(hi)}" if hi is not None else "") if x)
    kind = "a whole number" if integer else "a finite number"
    want = f"{kind} {rng}".strip()

    def parse(text: str) -> float | int:
        try:
            v: float | int = int(text, 10) if integer else float(text)
        except ValueError:
            if integer:
                try:
                    f = float(text)
                except ValueError:
                    f = math.nan
                if math.isfinite(f) and f.is_integer() and abs(f) < 2**63:
                    v = int(f)
                else:
                    raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}") from None
            else:
                raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}") from None
        if not math.isfinite(v) or (lo is not None and (v <= lo if lo_open else v < lo)) \
                or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}")
        return v
    return parse


def _finite(name: str):
    return _number(name)


def _file_name(text: str) -> str:
    """A file option's value: an empty one would read as "not given" and write nothing."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must name a file, got {text!r}")
    return text


def _allow_large(p: argparse.ArgumentParser) -> None:
    p.add_argument("--allow-large", action="store_true",
                   help="run work past the size limits (steps, points, frames, memory) that are otherwise refused")


def _progress(args: argparse.Namespace) -> bool:
    """Progress bars only for a person at a terminal (stderr a TTY), never in pipes or tests."""
    if getattr(args, "no_progress", False):
        return False
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def _run_settings(args: argparse.Namespace):
    from .reduced.simulate import RunSettings
    s = RunSettings(t_transient=args.t_transient, t_measure=args.t_measure, dt=args.dt)
    # whole numbers of steps, positive: checked before anything else, in the options' words
    _, n_me, every = s.steps({"dt": "--dt", "t_transient": "--t-transient", "t_measure": "--t-measure"})
    samples = -(-n_me // every)
    if samples < MIN_SAMPLES:
        raise GaitshiftError(f"--t-measure {args.t_measure:g} holds {samples} sample(s) (one per {s.sample_dt:g}); "
                             f"gaits need at least {MIN_SAMPLES}: use --t-measure >= {MIN_SAMPLES * s.sample_dt:g}")
    return s


def _check_resolution(model: Any, params: Any, dt: float, what: str | None = "--dt") -> None:
    from .experiments.executor import check_resolution
    check_resolution(model, params, dt, what)


def _add_grid_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--from", dest="start", type=_finite("--from"), required=True, help="first value of the swept parameter")
    p.add_argument("--to", dest="stop", type=_finite("--to"), required=True, help="last value (inclusive)")
    p.add_argument("--step", type=_finite("--step"), required=True, help="grid step (its sign must point from --from to --to)")
    p.add_argument("--both-directions", action="store_true",
                   help="also sweep back from --to to --from (down, or up for a grid given from the top)")
    p.add_argument("--loop", action="store_true",
                   help="with --both-directions: the down sweep continues from the up sweep's end state (a "
                        "hysteresis loop) instead of starting fresh at --to")


def _add_sweep_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-progress", action="store_true", help="no progress bar (bars show only on a terminal)")
    p.add_argument("--executor", choices=("serial", "local", "dask"), default=None,
                   help="where lanes run: this process (reduced models' default: one compiled batch; bodies: one "
                        "mujoco.batch on --workers threads; fit's default), local worker processes each stepping "
                        "its lanes in one batch (bodies' default), or a Dask cluster")
    p.add_argument("--workers", type=_number("--workers", lo=1, integer=True),
                   help="worker processes / Dask tasks, or the batch's threads with the serial executor "
                        "(default: CPU count)")
    p.add_argument("--scheduler", help="Dask scheduler address, with --executor dask")
    p.add_argument("--duration", type=_number("--duration", lo=0, lo_open=True), default=BODY_POINT_S["duration"],
                   help="embodied: simulated seconds per point (metrics from the second half)")
    p.add_argument("--slow-duration", type=_number("--slow-duration", lo=0, lo_open=True),
                   default=BODY_POINT_S["slow_duration"], help="embodied: seconds per point below omega 0.9 (slow strides)")
    _allow_large(p)


def _add_seed(p: argparse.ArgumentParser, help: str) -> None:
    p.add_argument("--seed", type=_number("--seed", lo=0, hi=MAX_SEED, integer=True), default=0, help=help)


BODY_POINT_S = {"duration": 20.0, "slow_duration": 40.0}
"""`sweep`'s body seconds per point (embodied models only)."""
REDUCED_TIME = {"t_transient": 100.0, "t_measure": 100.0, "dt": 0.01}
"""The reduced runs' time options' defaults (model units)."""


def _add_time_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--t-transient", type=_number("--t-transient", lo=0), default=REDUCED_TIME["t_transient"],
                   help="discarded time (model units)")
    p.add_argument("--t-measure", type=_number("--t-measure", lo=0, lo_open=True), default=REDUCED_TIME["t_measure"],
                   help="measured time (model units)")
    p.add_argument("--dt", type=_number("--dt", lo=0, lo_open=True), default=REDUCED_TIME["dt"], help="RK4 step")
    _add_seed(p, "seed of the random initial phases and perturbations")


def _check_scheduler_address(address: str) -> None:
    """A malformed or silent --scheduler is refused before anything is made (dask raises a
    ValueError for the one and times out on the other only once the output folder exists): the
    address is parsed, and a TCP one must accept a connection within 5 s."""
    import socket
    try:
        from distributed.comm import parse_address, parse_host_port
    except ImportError:
        return  # the executor names the missing package
    try:
        scheme, loc = parse_address(address)
        host, port = parse_host_port(loc) if scheme in ("tcp", "tls", "ws", "wss") else (None, None)
    except (ValueError, TypeError) as e:
        raise GaitshiftError(f"--scheduler {address!r} is not a scheduler address ({e}); give it as "
                             "tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786") from None
    if host is not None:
        try:
            socket.create_connection((host, port), timeout=5.0).close()
        except OSError as e:
            raise GaitshiftError(f"cannot reach the Dask scheduler at {address} ({e}); start one "
                                 "(`dask scheduler`) or give its address") from None


def _check_workers(args: argparse.Namespace, executor: str) -> None:
    if args.scheduler and executor != "dask":
        raise GaitshiftError("--scheduler is for --executor dask")
    if executor == "dask" and not args.scheduler:
        raise GaitshiftError("--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")
    if executor == "dask":
        _check_scheduler_address(args.scheduler)
    if executor == "local":
        _check_cpus(args)


def _check_cpus(args: argparse.Namespace) -> None:
    """Worker processes (a local executor's, stability --gaits'): no more than this machine's CPUs."""
    import os
    cpus = os.cpu_count() or 1
    allow = getattr(args, "allow_large", None)  # (stability has no --allow-large)
    if args.workers is not None and args.workers > cpus and not allow:
        raise GaitshiftError(f"--workers {args.workers} is more than this machine's {cpus} CPUs (each worker "
                             f"holds a model, a body ~200 MB); use --workers {cpus}" + (", or pass --allow-large" if allow is not None else ""))


def _check_plot_path(path: str) -> None:
    from .output.files import check_file_target
    check_file_target(path, FRAME_SUFFIXES, "--plot")


def cmd_reduced(args: argparse.Namespace) -> int:
    from .experiments.executor import check_reduced_cost
    from .output.files import dumps, versions
    from .reduced.models import get_model
    model = get_model(args.model)
    args.reference = args.reference or model.leg_names[0]
    if args.reference not in model.leg_names:
        raise GaitshiftError(f"unknown leg {args.reference!r} for {model.name}; valid: {', '.join(model.leg_names)}")
    values = _settings(args.set)
    if args.omega is not None:
        if model.is_kik:
            raise GaitshiftError(f"{model.name} has no omega; set its parameters with --set (e.g. --set k=0.8)")
        _refuse_set(values, {"omega": "--omega"})
        values["omega"] = args.omega
    params = model.make_params(**values)
    settings = _run_settings(args)
    _check_resolution(model, params, settings.dt)
    check_reduced_cost(settings, 1, 1, len(model.state_names), args.allow_large, what="the run")
    if args.plot:
        _check_plot_path(args.plot)
    from .reduced.simulate import run_single
    metrics, batch = run_single(model, params, seed=args.seed, settings=settings,
                                reference=model.leg_names.index(args.reference))
    if args.plot:
        from .analysis.gait import display_name
        from .output import figures
        from .reduced.simulate import leg_phases
        figures.phases_figure(args.plot, batch.t, leg_phases(model, params, batch.states[0]), model.leg_names,
                              f"{model.name}: {display_name(metrics['gait'])}")
    if args.json:
        print(dumps({"model": model.name, "params": dataclasses.asdict(params), "seed": args.seed,
                     **metrics, "versions": versions()}))
    else:
        print(f"{model.name}  {', '.join(f'{k}={v}' for k, v in dataclasses.asdict(params).items())}")
        print(f"gait: {metrics['gait']}   v = {metrics['v']:.4f}   stride frequency = {metrics['stride_frequency']:.4f}")
        if not metrics.get("diverged"):
            from .analysis.gait import format_phase
            print("relative phase: " + "  ".join(f"{n} {format_phase(metrics[f'phase_{n}'], 3)}"
                                                 for n in model.leg_names))
            print("duty factor:    " + "  ".join(f"{n} {metrics[f'duty_{n}']:.3f}" for n in model.leg_names))
        if "X_amp" in metrics:
            print(f"hip sway amplitude X_amp = {metrics['X_amp']:.4f}")
    return 0


SWEEP_DECIDED = {"duration": "--duration / --slow-duration", "seed": "--seed", "record": "the sweep (never recorded)",
                 "model": "the model argument"}


_NOTES: list[str] = []
"""Notes on a --config file (an older file, another body), printed once the command has run: a
refused command prints its one error line only."""


def _note(text: str) -> None:
    _NOTES.append(text)


def _config_file(path: str | None, body: str, drop: Sequence[str] = (), own_body: bool = False) -> dict[str, Any]:
    """The EpisodeConfig fields of a config.json written by `run` or `fit` (its "config" object),
    without ``drop`` and without nulls (an older file's "the body's default"); {} without --config. A missing, unreadable or foreign file is one line.
    Unless the command names its own body (``own_body``: --model-file), a file whose body's MJCF has
    changed since it was written (its "body_sha256") is run, with a note that its numbers will differ."""
    if path is None:
        return {}
    import json
    from .experiments.episode import BEFORE_FIELD, EpisodeConfig, located_config, stored_settings
    try:
        data = json.loads(Path(path).read_text())
        fields = data["config"]
        if not isinstance(fields, dict):
            raise TypeError("'config' is not an object")
    except FileNotFoundError:
        raise GaitshiftError(f"--config {path!r} does not exist") from None
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as exc:
        raise GaitshiftError(f"--config {path!r} is not a gaitshift config.json ({type(exc).__name__}: "
                             f"{' '.join(str(exc).split())}); give the config.json of a run or a fit") from None
    names = {f.name for f in dataclasses.fields(EpisodeConfig)}
    unknown = sorted(set(fields) - names)
    if unknown:
        raise GaitshiftError(f"--config {path!r} has settings this version does not know: {', '.join(unknown)}")
    if fields.get("model", body) != body:
        raise GaitshiftError(f"--config {path!r} is a {fields['model']} config, not a {body} one")
    filled = sorted(k for k, v in fields.items() if v is None and k != "model_file")
    if filled:  # written before every field had a value: say which take today's defaults
        _note(f"note: {path} leaves {', '.join(filled)} unset (an older gaitshift's file); "
              f"they take this version's {body} defaults, so its numbers may differ")
    today = dataclasses.asdict(EpisodeConfig(model=body))
    before = sorted(k for k in BEFORE_FIELD if k not in fields and k not in drop and BEFORE_FIELD[k] != today[k])
    if before:  # written before a field whose default changed the numbers: it keeps what it ran with
        _note(f"note: {path} predates {', '.join(before)}; it runs as it was written, with "
              f"{', '.join(f'{k}={BEFORE_FIELD[k]:g}' for k in before)} (--set to change it)")
    fields = located_config(data, path)
    if not own_body:
        _note_changed_body(path, data, fields, body)
    return {k: v for k, v in stored_settings(fields).items() if k not in drop and k != "model"}


def _note_changed_body(path: str, data: dict[str, Any], fields: dict[str, Any], body: str) -> None:
    """A config.json replayed on a body other than the one it ran on says so: by its body_sha256, or,
    in a file from before outputs carried it, by read-out gains other than the packaged body's (the
    gains are calibrated per body, so new packaged gains mean a new packaged body)."""
    from .experiments.episode import EpisodeConfig, body_change, stored_sha256
    from .models.body import DEFAULT_GAINS
    model_file = fields.get("model_file")
    which = model_file or f"the packaged {body}.xml"
    if stored_sha256(data) is not None:
        try:
            change = body_change(data, EpisodeConfig(model=body, model_file=model_file))
        except GaitshiftError:
            raise GaitshiftError(f"--config {path!r} ran on model_file {model_file!r}, which cannot be read; "
                                 "give the body with --model-file") from None
        if change:
            _note(f"note: {path} ran on another version of {which} ({change}): "
                  "its numbers will differ; --model-file with that version reproduces them")
        return
    if model_file is None:
        packaged = DEFAULT_GAINS[body]
        own = {"gain_roll": packaged.k_roll, "gain_pitch": packaged.k_pitch, "gain_twist": packaged.k_twist}
        moved = [k for k, v in own.items() if isinstance(fields.get(k), (int, float)) and fields[k] != v]
        if moved:
            _note(f"note: {path} names no body (written before outputs carried body_sha256) and holds read-out "
                  f"gains other than the packaged {body}'s ({', '.join(f'{k} {fields[k]:g}, now {own[k]:g}' for k in moved)}): "
                  f"if it ran on an earlier packaged {body}.xml, its numbers will differ")


def _model_file(args: argparse.Namespace, overrides: dict[str, Any]) -> dict[str, Any]:
    """``overrides`` with --model-file's body (it overrides a --config file's, as in `run`); the file
    must exist. Its read-out gains are the --config's or --set's (a fit's best/config.json carries
    both), otherwise the packaged body's."""
    if args.model_file is None:
        return overrides
    _check_model_file(args.model_file)
    return {**overrides, "model_file": args.model_file}


def _check_model_file(path: str) -> None:
    if not path.strip():
        raise GaitshiftError("--model-file is empty; give an MJCF file")
    if not Path(path).is_file():
        raise GaitshiftError(f"--model-file {path!r} " + ("is a folder; give an MJCF file" if Path(path).is_dir()
                                                          else "does not exist"))


def _embodied_sweep_job(args: argparse.Namespace, param: str, values: tuple[float, ...],
                        second: tuple[str, tuple[float, ...]] | None, executor: str) -> tuple[Any, dict[str, Any]]:
    from .experiments.embodied_runner import EmbodiedRunnerSpec, spec_identity, threads_for
    from .experiments.episode import NOT_APPLICABLE, NUMERIC_FIELDS, make_config
    from .experiments.sweep import loop_identity
    body = args.model.removeprefix("embodied-")
    for name in REDUCED_TIME:
        if _given(args, name):
            raise GaitshiftError(f"--{name.replace('_', '-')} {getattr(args, name):g} is a reduced model's; "
                                 f"{args.model} simulates --duration (--slow-duration below omega_m 0.9) body "
                                 "seconds per point: drop it")
    decided = {**SWEEP_DECIDED, param: "the sweep (--from/--to/--step)",
               **({second[0]: "the map (--map-from/--map-to/--map-step)"} if second else {}),
               **({"model_file": "--model-file"} if args.model_file else {})}
    overrides = _episode_settings(args.set, decided)
    overrides = _model_file(args, {**_config_file(args.config, body, tuple(decided) + tuple(overrides),
                                                  own_body=args.model_file is not None), **overrides})
    sweepable = [n for n in NUMERIC_FIELDS if n not in NOT_APPLICABLE.get(body, {})]
    for name in (param,) + ((second[0],) if second else ()):
        if name not in sweepable:
            raise GaitshiftError(f"unknown parameter {name!r} for {args.model}; valid: {', '.join(sweepable)}")
    if second and second[0] == param:
        raise GaitshiftError(f"--map-param {param} is the swept --param; choose another")
    make_config(model=body, **overrides)  # the fixed settings alone, then with the grid's ends below
    spec = EmbodiedRunnerSpec(body, segment_duration=args.duration, slow_duration=args.slow_duration,
                              overrides=overrides, nthread=threads_for(executor, args.workers))
    identity = {"model": args.model, "param": param, "values": values, "second": second,
                "both_directions": args.both_directions, **loop_identity(args.loop),
                "spec": spec_identity(spec),
                "seed": args.seed, "perturbation": args.perturbation}
    return spec, identity


def _sweep_points(values: Sequence[float], both: bool, second: tuple[str, Sequence[float]] | None) -> int:
    return len(values) * (2 if both else 1) * (len(second[1]) if second else 1)


def cmd_sweep(args: argparse.Namespace) -> int:
    import os
    from .experiments.executor import (SweepJob, check_embodied_cost, check_memory, check_reduced_cost, check_size,
                                       run_sweep, store_path)
    from .experiments.sweep import grid, lanes_for
    from .output.files import check_out_folder, ensure_dir, versions, write_csv, write_json
    if args.model not in SWEEP_MODELS:
        raise GaitshiftError(f"unknown model {args.model!r}; valid: {', '.join(SWEEP_MODELS)}")
    values = grid(args.start, args.stop, args.step)
    second = None
    if args.map_param or any(v is not None for v in (args.map_from, args.map_to, args.map_step)):
        if not args.map_param or None in (args.map_from, args.map_to, args.map_step):
            raise GaitshiftError("a map needs all of --map-param, --map-from, --map-to and --map-step")
        second = (args.map_param, grid(args.map_from, args.map_to, args.map_step,
                                       ("--map-from", "--map-to", "--map-step")))
    n_points = _sweep_points(values, args.both_directions, second)
    check_size("the sweep: its points", n_points, "sweep_points", args.allow_large)
    check_memory(f"the table of {n_points:,} points", n_points * 2000.0, args.allow_large)
    lanes = lanes_for(values, args.both_directions, second, loop=args.loop)  # refuses --loop alone
    embodied = args.model in EMBODIED_MODELS
    # embodied: local worker processes, each stepping its lanes together in one batch (for the
    # 2 lanes of an up/down sweep this beats one 2-thread batch: 6.3 s against 8.4 s, README)
    executor = args.executor or ("local" if embodied else "serial")
    _check_workers(args, executor)
    if executor == "serial" and not embodied and args.workers is not None:
        raise GaitshiftError(f"--workers {args.workers}: a reduced sweep on the serial executor runs every lane in "
                             "one compiled batch, with no workers; give --executor local (or dask) to use them")
    check_out_folder(args.out, "sweep")
    if embodied:
        param = args.param or "omega"
        spec, identity = _embodied_sweep_job(args, param, values, second, executor)
        workers = args.workers or os.cpu_count() or 1
        check_embodied_cost(spec, lanes, param, workers, args.allow_large)
        is_kik = False
    else:
        spec, identity, param, is_kik = _reduced_sweep_job(args, values, second)
        from .reduced.models import get_model
        n_state = len(get_model(args.model).state_names)
        # lanes run together, one point at a time: steps for all, memory for one batch
        check_reduced_cost(spec.settings, len(lanes), len(values), n_state, args.allow_large)
    out = ensure_dir(args.out)
    job = SweepJob(spec, param, args.seed, args.perturbation, store_path(out), identity)
    rows = run_sweep(job, lanes, executor=executor, workers=args.workers, scheduler=args.scheduler,
                     progress=_progress(args))
    write_csv(out / "sweep.csv", rows)
    write_json(out / "sweep.json", {"config": identity, "executor": executor, "workers": args.workers,
                                    "versions": versions()})
    if args.plot:
        from .output import figures
        if second:
            figures.gait_map_figure(out / "gait_map.png", rows, param, second[0], args.model)
        elif is_kik:
            figures.kik_figure(out / "kik.png", rows, param)
        else:
            # an embodied row's v is the body's forward speed (m/s), coloured by its CPG gait
            figures.speed_figure(out / "speed.png", rows, param,
                                 f"{args.model}: v({param})" + (", coloured by the CPG phases' gait" if embodied else ""),
                                 ylabel="forward speed v (m/s)" if embodied else "mean speed v (model units)")
    from .analysis.transitions import gait_table
    if second:  # a map: one table per value of its second parameter
        for w in second[1]:
            print(f"{second[0]} = {w:g}")
            print("\n".join(gait_table([r for r in rows if abs(float(r[second[0]]) - w) < 1e-9], param)))
    else:
        print("\n".join(gait_table(rows, param)))
    print(f"wrote {out / 'sweep.csv'} ({len(rows)} rows)")
    return 0


def _reduced_sweep_job(args: argparse.Namespace, values: tuple[float, ...],
                       second: tuple[str, tuple[float, ...]] | None) -> tuple[Any, dict[str, Any], str, bool]:
    from .reduced.models import get_model
    from .experiments.sweep import loop_identity
    from .reduced.simulate import ReducedRunnerSpec
    model = get_model(args.model)
    if args.model_file is not None:
        raise GaitshiftError(f"--model-file is a body's MJCF; {args.model} is a reduced model (use embodied-*)")
    if args.config is not None:
        raise GaitshiftError(f"--config {args.config!r} is a body's config.json and {args.model} a reduced model: "
                             "drop it and give the model's parameters with --set NAME=VALUE")
    for name in BODY_POINT_S:
        if _given(args, name):
            raise GaitshiftError(f"--{name.replace('_', '-')} {getattr(args, name):g} is a body's seconds per point; "
                                 f"{args.model} runs --t-transient + --t-measure model time units per point: drop it")
    param = args.param or model.sweep_default
    for name in (param,) + ((second[0],) if second else ()):
        if name not in model.settable_names:
            raise GaitshiftError(f"unknown parameter {name!r} for {model.name}; valid: {', '.join(model.settable_names)}")
    if second and second[0] == param:
        raise GaitshiftError(f"--map-param {param} is the swept --param; choose another")
    overrides = _settings(args.set)
    _refuse_set(overrides, {param: "the sweep (--from/--to/--step)",
                            **({second[0]: "the map (--map-from/--map-to/--map-step)"} if second else {})})
    if model.is_kik and "k" in (param,) + ((second[0],) if second else ()):
        _refuse_set(overrides, {"k_x": "the swept k", "k_y": "the swept k"})
    base = model.make_params(**overrides)
    settings = _run_settings(args)
    # check every grid corner before any work: ranges, and that dt resolves the fastest one
    corners = [{param: v} for v in (values[0], values[-1])]
    if second:
        corners = [{**c, second[0]: w} for c in corners for w in (second[1][0], second[1][-1])]
    for c in corners:
        _check_resolution(model, model.make_params(base, **c), settings.dt)
    # what decides the numbers (not how they are run): a rerun with the same identity resumes
    identity = {"model": model.name, "param": param, "values": values, "second": second,
                "both_directions": args.both_directions, **loop_identity(args.loop),
                "params": dataclasses.asdict(base),
                "settings": dataclasses.asdict(settings), "seed": args.seed, "perturbation": args.perturbation}
    return ReducedRunnerSpec(model.name, base, settings), identity, param, model.is_kik


STABILITY_DT = 0.01
"""The rates the standstill analysis accepts are those the default RK4 step resolves."""


def cmd_stability(args: argparse.Namespace) -> int:
    from .reduced import stability
    from .output.files import dumps, versions
    from .reduced.models import get_model
    try:
        model = get_model(args.model)
    except GaitshiftError:
        model = None
    if model is None or model.is_kik:
        raise GaitshiftError(f"stability is defined for the CPG models, not {args.model!r}; "
                             "valid: quadruped, biped (reduced-quadruped, reduced-biped)")
    if args.workers is not None and not args.gaits:
        raise GaitshiftError(f"--workers {args.workers} is for --gaits (the standstill's analysis runs in this process); "
                             "give --gaits, or leave --workers out")
    _check_cpus(args)
    values = _settings(args.set)
    params = model.make_params(**values)
    _check_resolution(model, params, STABILITY_DT, what=None)
    n0 = params.m / len(model.leg_names)
    # eigenvalues at the user's omega, else halfway to the resting load (where standstill exists)
    if "omega" in values and params.omega >= n0:
        raise GaitshiftError(f"--set omega={params.omega:g}: the standstill exists only below the resting load "
                             f"m / {len(model.leg_names)} = {n0:g}; give omega below {n0:g}")
    omega = params.omega if "omega" in values else 0.5 * n0
    at = dataclasses.replace(params, omega=omega)
    threshold = stability.standstill_threshold(model, params)
    eig = stability.standstill_eigenvalues(model, at)
    out: dict[str, Any] = {"model": model.name, "params": dataclasses.asdict(at),
                           "eigenvalues": [[z.real, z.imag] for z in eig], "threshold": threshold,
                           "max_real": float(eig[0].real), "stable": bool(eig[0].real < 0)}
    if model.name == "reduced-biped":
        src = stability.source_eigenvalues(at)
        out["source_eigenvalues"] = [[complex(z).real, complex(z).imag] for z in src]
        out["source_threshold"] = params.m / 2
    lo, hi = (stability.simulated_growth(model, dataclasses.replace(params, omega=threshold * f))
              for f in (0.97, 1.03)) if 0 < threshold and 1.03 * threshold < n0 else (None, None)
    if lo is not None:
        out["simulation"] = [dataclasses.asdict(lo), dataclasses.asdict(hi)]
    # the in-phase orbit (pronk / hop): Floquet multipliers, checked by the plain equations either side
    gait = stability.IN_PHASE_GAIT[model.legs]
    found = stability.in_phase_edge(model, params)
    edge = found.omega
    orbit: dict[str, Any] = {"gait": gait, "threshold": edge, "status": found.status}
    if found.grows_below is not None:
        orbit["grows_below"] = found.grows_below
        orbit["simulation"] = [{"omega": f * edge, "rate": stability.in_phase_simulated_growth(
            model, dataclasses.replace(params, omega=f * edge), found.grows_below)} for f in (0.97, 1.03)]
    out["in_phase"] = orbit
    if args.gaits and args.json:
        # the JSON goes to stdout; the progress of the minute-long follow to stderr, as without --json
        out["gaits"] = _gait_edges(model, params, stability, echo=None, workers=_stability_workers(args),
                                   progress=lambda line: print("  " + line, file=sys.stderr, flush=True))
    if args.json:
        print(dumps({**out, "versions": versions()}))
        return 0
    print(f"{model.name} standstill at ω = {omega:g} (m = {params.m:g})")
    print("numerical eigenvalues: " + "  ".join(f"{z.real:+.5f}{z.imag:+.5f}i" for z in eig))
    if "source_eigenvalues" in out:
        print("source's Eq. (6):      " + "  ".join(f"{a:+.5f}{b:+.5f}i" for a, b in out["source_eigenvalues"]))
    print(f"standstill loses stability at ω = {threshold:.6f}" +
          (f" (the source claims m/2 = {params.m / 2:g})" if "source_threshold" in out else ""))
    if lo is not None:
        print(f"simulation: {lo.outcome} at ω = {lo.omega:.4f} (rate {lo.rate:+.4f}), "
              f"{hi.outcome} at ω = {hi.omega:.4f} (rate {hi.rate:+.4f})")
    if "simulation" in orbit:
        a, b = orbit["simulation"]
        print(f"{gait} (every leg in phase) is stable above ω = {edge:.6f} (Floquet multipliers of one stride); "
              f"below it a {orbit['grows_below']} grows")
        print(f"simulation: the {orbit['grows_below']} perturbation's rate {a['rate']:+.4f} at ω = {a['omega']:.4f}, "
              f"{b['rate']:+.4f} at ω = {b['omega']:.4f}")
    else:
        low = stability.IN_PHASE_MIN * n0
        print(f"{gait} (every leg in phase): " + {
            "edge": f"stable above ω = {edge:.6f} (too close to m/{len(model.leg_names)} = {n0:g} to check by simulation)",
            "no orbit": f"no orbit up to ω = 10 (the legs stop up to m/{len(model.leg_names)} = {n0:g})",
            "unstable": "unstable at ω = 10, the top of the scan",
            "stable": f"stable from ω = 10 down to {low:g} ({stability.IN_PHASE_MIN:g} m/{len(model.leg_names)}, "
                      "the lowest analysed)"}[found.status])
    if args.gaits:
        print("each gait's orbit (Poincaré section, Newton, multipliers of the return map), followed both ways:", flush=True)
        _gait_edges(model, params, stability, echo=lambda line: print("  " + line, flush=True),
                    progress=lambda line: print("  " + line, file=sys.stderr, flush=True), workers=_stability_workers(args))
    return 0


def _stability_workers(args: argparse.Namespace) -> int:
    import os
    return args.workers or os.cpu_count() or 1


def _gait_side(e: dict[str, Any], end: str) -> str:
    if e["reason"] == "holds":
        return end
    return f"{e['omega']:.3f} ({'turns unstable' if e['reason'] == 'unstable' else 'orbit lost'})"


def _gait_edges(model: Any, params: Any, stability: Any, echo: Callable[[str], None] | None,
                progress: Callable[[str], None] | None = None, workers: int = 1) -> dict[str, Any]:
    """Each gait of GAIT_STARTS followed both ways from its settled orbit to where it turns unstable
    or is lost, each side a task (``stability.gait_side``) on ``workers`` processes; a gait not
    stable at its start (for these parameters) is 'absent', with the reason. ``progress`` hears each
    side as it finishes (the walk's long strides take minutes)."""
    from .experiments.executor import run_tasks
    starts = stability.GAIT_STARTS[model.legs]
    tasks = [(model.name, params, gait, start, way) for gait, start in starts.items() for way in ("down", "up")]
    if progress is not None:
        progress(f"following {', '.join(starts)} both ways ({len(tasks)} sides on {min(workers, len(tasks))} "
                 "worker(s)) …")

    def done(i: int) -> None:
        if progress is not None:
            progress(f"{tasks[i][2]} {tasks[i][4]}: done")
    sides = dict(zip(((t[2], t[4]) for t in tasks), run_tasks(stability.gait_side, tasks, workers, done)))
    out: dict[str, Any] = {}
    for gait, start in starts.items():
        down, up = sides[gait, "down"], sides[gait, "up"]
        if isinstance(down, str):  # no stable orbit at its start: both sides say so
            assert isinstance(up, str), (gait, up)
            out[gait] = {"start": start, "absent": down}
            if echo is not None:
                echo(f"{gait}: not followed ({down})")
            continue
        edges: dict[str, Any] = {"start": start}
        for way, e in (("down", down), ("up", up)):
            edges[way] = {"omega": e.omega, "reason": e.reason,
                          "leading": None if e.leading is None else [e.leading.real, e.leading.imag]}
        out[gait] = edges
        if echo is not None:
            echo(f"{gait}: stable from ω = {_gait_side(edges['down'], '0.05 or below')} to "
                 f"{_gait_side(edges['up'], '10 or above')} (followed from {start:g})")
    return out


def cmd_reproduce(args: argparse.Namespace) -> int:
    from .output.files import check_out_folder
    check_out_folder(args.out, "reproduce")
    from .experiments.reproduce import ReproduceConfig, reproduce
    rows = reproduce(args.out, ReproduceConfig(seed=args.seed, quick=args.quick), progress=_progress(args))
    counts = {v: sum(r.verdict == v for r in rows) for v in ("reproduced", "not reproduced", "refuted")}
    print(f"report: {Path(args.out) / 'report.md'}   " + ", ".join(f"{n} {k}" for k, n in counts.items()))
    return 0


def _video_options(args: argparse.Namespace):
    from .experiments.media import VideoOptions
    return VideoOptions(fps=args.fps, width=args.width, height=args.height, camera=args.camera,
                        overlay=not args.no_overlay, shadows=args.shadows)


def _add_media_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--video", type=_file_name, metavar="MP4|GIF", help="render the episode to a video (.mp4 or .gif)")
    p.add_argument("--rrd", type=_file_name, metavar="RRD", help="save a rerun recording (open it with `rerun FILE`)")
    p.add_argument("--fps", type=_number("--fps", lo=1, hi=1000), default=30.0, help="video frames per simulated second")
    p.add_argument("--width", type=_number("--width", lo=1, hi=16384, integer=True), default=640,
                   help="video width in pixels (even for MP4; at most the model's framebuffer)")
    p.add_argument("--height", type=_number("--height", lo=1, hi=16384, integer=True), default=480,
                   help="video height in pixels (even for MP4)")
    p.add_argument("--camera", help="a model camera (default: a free camera tracking the trunk)")
    p.add_argument("--no-overlay", action="store_true", help="no stance/swing boxes in the video")
    p.add_argument("--shadows", action="store_true", help="render shadows (about 5x slower on a CPU)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (bars show only on a terminal)")
    _allow_large(p)


VIDEO_ONLY = ("fps", "width", "height", "camera", "no_overlay", "shadows")
"""The media options only the video reads (the recording has no camera or frames)."""


def _check_video_only(args: argparse.Namespace) -> None:
    """A video option without --video would be ignored: refused, before any work."""
    if not args.video:
        given = [d for d in VIDEO_ONLY if _given(args, d)]
        if given:
            flag = "--" + given[0].replace("_", "-")
            raise GaitshiftError(f"{flag} applies to --video, which is not given; give --video FILE.mp4, or leave {flag} out")


def _check_frames(args: argparse.Namespace, span_s: float) -> None:
    from .experiments.executor import check_memory, check_size
    if not args.video:
        return
    frames = math.floor(span_s * args.fps + 1e-9) + 1
    check_size(f"the video: {span_s:g} s at {args.fps:g} fps", frames, "video_frames", args.allow_large,
               unit=" frames", eta_s=frames / 14.0)
    if Path(args.video).suffix.lower() == ".gif":  # GIF frames are kept in memory until the end
        check_memory(f"the GIF of {frames:,} frames", frames * args.width * args.height * 3.0, args.allow_large)


def _write_media(args: argparse.Namespace, config: dict[str, Any], traj: dict[str, Any],
                 origin: dict[str, Any] | None = None) -> None:
    """The video and the recording a run or a render asks for; ``origin`` goes inside them beside
    the config (media.provenance)."""
    from .experiments import media
    # with --json, stdout holds the one JSON object: what was written goes to stderr
    say = sys.stderr if getattr(args, "json", False) else sys.stdout
    if args.video:
        from tqdm import tqdm
        n_frames = media.video_frames(traj, args.fps)
        with tqdm(total=n_frames, desc="rendering", unit="frame", disable=not _progress(args), leave=False) as bar:
            n = media.write_episode_video(args.video, config, traj, _video_options(args),
                                          on_frame=lambda t, f: bar.update(1), origin=origin)
        print(f"video: {args.video} ({n} frames)", file=say)
    if args.rrd:
        media.write_episode_recording(args.rrd, config, traj, origin=origin)
        print(f"recording: {args.rrd} (open with: rerun {args.rrd})", file=say)


RUN_PARSER_DEFAULTS = {"omega": 1.5, "duration": 20.0, "seed": 0, "feedback": "trunk", "control_period": 0.01,
                       "model_file": None}
"""`run`'s option defaults (the parser's, in one place; they equal EpisodeConfig's, tested): an
option the command line does not give leaves a --config file's value."""
RUN_DECIDED = {"model": "the model argument", "omega": "--omega", "duration": "--duration", "seed": "--seed",
               "feedback": "--feedback", "control_period": "--control-period", "model_file": "--model-file",
               "record": "run (it always records)"}


def _stored_ramp(path: str) -> list[float] | None:
    """The "omega_ramp" of a run's config.json (None: one omega, or a file without it)."""
    import json
    try:
        ramp = json.loads(Path(path).read_text()).get("omega_ramp")
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        return None  # _config_file names what is wrong with the file
    if ramp is None:
        return None
    if not (isinstance(ramp, list) and ramp and all(isinstance(w, (int, float)) and not isinstance(w, bool)
                                                    and math.isfinite(w) and w >= 0 for w in ramp)):
        raise GaitshiftError(f"--config {path!r}: its omega_ramp is not a list of omega_m >= 0; give the "
                             "config.json of a run, or --omega-ramp")
    return [float(w) for w in ramp]


def _protect_run_folder(out: Path, config: dict[str, Any], force: bool, ramp: list[float] | None = None) -> None:
    """An existing run folder of another model, configuration or ramp is replaced only with --force."""
    import json
    from .output.files import json_safe
    cfg_path = out / "config.json"
    if force or not cfg_path.exists():
        return
    try:
        stored = json.loads(cfg_path.read_text())
        old = stored["config"]
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
        raise GaitshiftError(f"{out} holds an unreadable config.json; use another --out, or --force to replace it") from None
    new = json_safe(config)
    old = _completed(old) if isinstance(old, dict) else {}
    diff = [k for k in new if old.get(k) != new[k]] + [k for k in old if k not in new]
    # a ramp run's file records its ramp, a one-omega run's none: either against the other is
    # another run (a ramp file written before the ramp was recorded reads as a one-omega run's: the
    # safe side). Between two ramps the ramp decides omega (its first value; files written before
    # that hold the option's default), so omega is compared through the ramp alone
    if stored.get("omega_ramp") != ramp:
        diff.append("omega_ramp")
    elif ramp is not None and "omega" in diff:
        diff.remove("omega")
    if diff:
        what = f"{old.get('model', '?')} omega {old.get('omega', '?')}"
        raise GaitshiftError(f"{out} holds another run ({what}; differs in {', '.join(diff[:4])}); "
                             f"use another --out, or --force to replace it")


RUN_FILES = ("config.json", "metrics.json", "trajectory.npz")
"""What `run` writes into its --out folder (media go where --video and --rrd say)."""


def _note_left_behind(out: Path, media: Sequence[str]) -> None:
    """--force replaces a run's own files; others in the folder (an earlier run's video) are left
    as they are, which a note says, so a stale video is not taken for the new run's."""
    mine = {Path(m).resolve() for m in media}
    left = sorted(p.name for p in out.iterdir() if p.name not in RUN_FILES and p.resolve() not in mine)
    if left:
        print(f"note: --force replaces {', '.join(RUN_FILES)} in {out}; it leaves {', '.join(left[:5])}"
              f"{' ...' if len(left) > 5 else ''} untouched (not this run's)", file=sys.stderr)


def _completed(stored: dict[str, Any]) -> dict[str, Any]:
    """A stored config as this version writes it (an older file's nulls become the body's
    defaults), so rerunning a run's own command into its folder is not refused; a config this
    version cannot build is compared as it is (and so differs)."""
    from .experiments.episode import make_config, stored_settings
    from .output.files import json_safe
    try:
        return json_safe(dataclasses.asdict(make_config(**stored_settings(stored))))
    except (GaitshiftError, TypeError):
        return stored


RAMP_MIN_SEGMENT_S = 2.0
"""A ramp segment shorter than this holds less than a few strides at low omega: refused."""


def _parse_ramp(text: str) -> list[float]:
    """--omega-ramp FROM:TO:STEP -> the segments' omega_m (up, then back down)."""
    from .experiments.episode import ramp_values
    try:
        start, stop, step = (float(x) for x in text.split(":"))
    except ValueError:
        raise GaitshiftError(f"--omega-ramp {text!r}: write FROM:TO:STEP, e.g. 0.4:4.8:0.4") from None
    if start < 0:
        raise GaitshiftError(f"--omega-ramp {text!r}: omega_m must be >= 0")
    if stop == start:
        raise GaitshiftError(f"--omega-ramp {text!r}: FROM equals TO, and a ramp needs two omega_m; give TO above "
                             f"FROM, or --omega {start:g}")
    try:
        values = ramp_values(start, stop, step)
    except GaitshiftError as e:  # grid()'s checks (finite, STEP's sign, landing on TO), in its words
        words = str(e)
        for opt, part in (("--step", "STEP"), ("--from", "FROM"), ("--to", "TO")):
            words = words.replace(opt, part)
        raise GaitshiftError(f"--omega-ramp {text!r}: {words}") from None
    return values


def _check_ramp(values: list[float], cfg: Any, what: str) -> None:
    """A ramp's segments, before any folder: each lasts at least RAMP_MIN_SEGMENT_S, and each
    omega_m is one the episode accepts at that length (its phase advance per control update)."""
    seg = cfg.duration / len(values)
    if seg < RAMP_MIN_SEGMENT_S:
        raise GaitshiftError(f"{what} makes {len(values)} segments of {seg:.3g} s in --duration {cfg.duration:g}; "
                             f"give --duration >= {RAMP_MIN_SEGMENT_S * len(values):g} or a larger step")
    for w in sorted(set(values)):
        try:
            dataclasses.replace(cfg, omega=w, duration=seg)
        except GaitshiftError as e:
            raise GaitshiftError(f"{what}: its segment at omega_m {w:g}: {e}") from None


def _with_bar(args: argparse.Namespace, total: int, desc: str, unit: str, work: Any) -> Any:
    """``work(on_progress)``, with a progress bar on a terminal (``on_progress(done, total)``)."""
    if not _progress(args):
        return work(None)
    from tqdm import tqdm
    with tqdm(total=total, desc=desc, unit=unit, leave=False) as bar:
        return work(lambda done, _total: bar.update(done - bar.n))


def cmd_run(args: argparse.Namespace) -> int:
    from .experiments.episode import make_config
    from .experiments.executor import check_memory, check_size
    from .experiments.media import check_outputs
    from .output.files import check_out_folder, dumps
    overrides = _episode_settings(args.set, RUN_DECIDED)
    _check_video_only(args)
    if args.omega_ramp and _given(args, "omega"):
        raise GaitshiftError(f"--omega {args.omega:g} and --omega-ramp {args.omega_ramp!r}: a ramp sets omega_m "
                             "segment by segment; give one of them")
    # a ramp run's config.json holds its ramp: --config replays it unless --omega-ramp (or --omega) gives another
    stored_ramp = _stored_ramp(args.config) if args.config and not args.omega_ramp else None
    if args.omega_ramp:
        ramp, ramp_what = _parse_ramp(args.omega_ramp), f"--omega-ramp {args.omega_ramp!r}"
    elif stored_ramp and not _given(args, "omega"):
        ramp, ramp_what = stored_ramp, f"the omega_ramp of --config {args.config!r}"
    else:
        ramp = None
    # a --config file is the base; options given on the command line and --set override it
    flags = {"omega": args.omega, "duration": args.duration, "seed": args.seed, "feedback": args.feedback,
             "control_period": args.control_period, "model_file": args.model_file}
    base = _config_file(args.config, args.model, tuple(overrides), own_body=args.model_file is not None)
    given = {k: v for k, v in flags.items() if not base or _given(args, k)}
    # a ramp's episode starts at its first omega_m, and each segment is checked at its own (not
    # at --omega's default, which the ramp never runs)
    ramp_omega = {"omega": ramp[0]} if ramp else {}
    cfg = make_config(model=args.model, **{**flags, **base, **given, **overrides, **ramp_omega})
    if ramp:
        _check_ramp(ramp, cfg, ramp_what)
    sizes = cfg.preflight()  # model file, control period: before any folder or simulation
    check_size(f"the episode: {cfg.duration:g} s of body time at the {sizes['timestep']:g} s step",
               sizes["physics_steps"], "episode_physics_steps", args.allow_large, unit=" physics steps",
               eta_s=cfg.duration / 100.0)
    check_memory(f"the trajectory of {cfg.duration:g} s", sizes["bytes"], args.allow_large)
    out = check_out_folder(args.out, "run")  # --force replaces a run's folder, never another command's
    for name in RUN_FILES:
        if (out / name).is_dir():
            raise GaitshiftError(f"{out / name} is a folder, where run writes its {name}; use another --out")
    config = dataclasses.asdict(cfg)
    _protect_run_folder(out, config, args.force, ramp)
    if args.video or args.rrd:  # bad media options fail before the simulation
        check_outputs(config, args.video, args.rrd, _video_options(args))
        _check_frames(args, sizes["control_steps"] * sizes["substeps"] * sizes["timestep"])
    if args.force and out.is_dir():  # (after every check: a refused command prints its one line only)
        _note_left_behind(out, [p for p in (args.video, args.rrd) if p])
        for p in (args.video, args.rrd):
            # the media this run writes into its own folder replace the old ones now: a run cut
            # before its video is written leaves none, not the previous run's beside the new
            # config.json (a file elsewhere is replaced only when the new one is complete)
            if p and Path(p).is_file() and Path(p).resolve().parent == out.resolve():
                Path(p).unlink()
    from .experiments.episode import run_episode, run_ramp, save
    if ramp:
        result = _with_bar(args, len(ramp), "ramp", "segment", lambda cb: run_ramp(cfg, ramp, on_progress=cb))
    else:
        result = _with_bar(args, sizes["control_steps"], "simulating", "step",
                           lambda cb: run_episode(cfg, on_progress=cb))
    out = save(result, args.out, ramp)
    if args.json:
        print(dumps(result.metrics))
    elif ramp:
        print(f"{args.model} ramp over ω_m {', '.join(f'{w:g}' for w in ramp)} "
              f"({result.metrics['segment_s']:g} s each), seed {cfg.seed}; saved {out}")
        for seg in result.metrics["ramp"]:
            if seg["diverged"]:  # no gait or speed: the simulation's state is not a body's
                print(f"  ω_m {seg['omega_m']:<4g} DIVERGED (MuJoCo's bad accelerations)")
                continue
            print(f"  ω_m {seg['omega_m']:<4g} contacts {str(seg['gait_contacts']):6s} phases {str(seg['gait_cpg']):6s} "
                  f"v {seg['forward_speed_m_s'] or 0:.3f} m/s{'  FELL' if seg['fell'] else ''}")
    else:
        m = result.metrics
        print(f"{args.model} ω_m={cfg.omega:g} ({cfg.omega_rad_s:.2f} rad/s), {cfg.duration:g} s, seed {cfg.seed}: "
              + (f"diverged within {m.get('simulated_s') or 0:.3g} s (MuJoCo's bad accelerations; no gait or speed); "
                 if m.get("diverged") else
                 f"gait {m.get('gait_cpg')} (phases) / {m.get('gait_contacts')} (contacts); "
                 f"v = {m.get('forward_speed_m_s') or 0:.3f} m/s; ")
              + f"fell: {m['fell']}; saved {out}")
    _write_media(args, config, result.trajectory, {"omega_ramp": ramp} if ramp else None)
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from .experiments.media import check_outputs, load_run
    if not (args.video or args.rrd):
        raise GaitshiftError("render needs --video and/or --rrd")
    _check_video_only(args)
    notes: list[str] = []
    config, traj, origin = load_run(args.run_dir, notes)
    check_outputs(config, args.video, args.rrd, _video_options(args))
    t = traj["time"]
    _check_frames(args, float(t[-1] - t[0]))
    for note in notes:  # after every check: a refused command prints its one line only
        print(note, file=sys.stderr)
    from .output.files import versions
    # the run's own versions and ramp go inside the media, today's as what rendered them
    _write_media(args, config, traj, {**origin, "rendered_by": versions()})
    return 0


MODES_SETTINGS = ("sigma", "lift_height", "lift_feedforward", "pitch_reflex", "gain_roll", "gain_pitch", "gain_twist")
"""The --set names `modes` reads: the time mapping's sigma, what the calibration commands, and the
config's gains shown beside the calibrated ones (a pitch reflex needs a gain_pitch)."""


def cmd_modes(args: argparse.Namespace) -> int:
    import math as _m
    from .experiments.calibration import (CALIBRATION_LIFT, calibrate_gains, check_lift_height, lift_transmission,
                                          measure_modes, static_response)
    from .experiments.episode import body_digest, make_config
    from .models.body import load_model
    from .models.names import SPECS, model_path
    from .output.files import dumps, versions
    from .reduced.biped import BipedParams
    from .reduced.quadruped import QuadrupedParams
    if args.model not in SPECS:
        raise GaitshiftError(f"unknown model {args.model!r}; valid: {', '.join(SPECS)}")
    if args.model_file is not None:
        _check_model_file(args.model_file)
    # the settings the time mapping and the calibration read, and the gains to set beside the
    # calibrated ones; checked before anything loads (any other setting would be ignored: refused)
    settings = _episode_settings(args.set, {"model": "the model argument", "model_file": "--model-file"})
    for name in settings:
        if name not in MODES_SETTINGS:
            raise GaitshiftError(f"--set {name}=... does not change what modes measures; it reads "
                                 f"{', '.join(MODES_SETTINGS)}")
    config = make_config(model=args.model, **settings)
    check_lift_height(config.lift_height)
    model = load_model(args.model_file or str(model_path(args.model)))
    spec = SPECS[args.model]
    config.check_lift_reach(model)  # a clamped lift would calibrate another H
    sigma = config.sigma
    if args.model == "quadruped":
        q = QuadrupedParams()
        springs = {"roll": (q.k_x, q.gamma_x), "pitch": (q.k_y, q.gamma_y), "twist": (q.k_psi, q.gamma_psi)}
    else:
        b = BipedParams()
        springs = {"roll": (b.k_x, b.gamma_x)}
    cal = calibrate_gains(model, spec, lift_height=config.lift_height, lift_feedforward=config.lift_feedforward,
                          pitch_reflex=config.pitch_reflex)
    modes = measure_modes(model, spec, args.method)
    rows = []
    for name, mode in modes.items():
        k, g = springs[name]
        rows.append({"mode": name, "omega_n_rad_s": mode.omega_n, "omega_n_model": mode.omega_n / sigma,
                     "zeta": mode.zeta, "fit_residual": mode.rms_residual,
                     "spring_sqrt_k": _m.sqrt(k), "spring_zeta": g / (2 * _m.sqrt(k)),
                     "lift_transmission": lift_transmission(model, spec, name)})
    names = ("gain_roll", "gain_pitch", "gain_twist") if args.model == "quadruped" else ("gain_roll",)
    values = {"gain_roll": cal.k_roll, "gain_pitch": cal.k_pitch, "gain_twist": cal.k_twist}
    calibrated = {n: float(f"{values[n]:.6g}") for n in names}  # as the --set line prints them
    try:  # what run / compare will be given must be a config they accept
        make_config(config, **calibrated)
    except GaitshiftError as exc:
        raise GaitshiftError(f"the gains calibrated on {args.model_file or 'the packaged body'} are not usable: {exc}") from None
    gains = {"calibrated": calibrated, "config": {n: getattr(config, n) for n in names},
             "set": " ".join(f"--set {n}={calibrated[n]:.6g}" for n in names)}
    linearity = None
    if args.linearity:
        linearity = [dataclasses.asdict(r) for r in static_response(
            model, spec, lift_height=config.lift_height, lift_feedforward=config.lift_feedforward,
            pitch_reflex=config.pitch_reflex)]
    if args.json:
        out = {"model": args.model, "model_file": args.model_file,
               "body_sha256": body_digest(dataclasses.replace(config, model_file=args.model_file)),
               "settings": {n: getattr(config, n) for n in MODES_SETTINGS}, "sigma": sigma,
               "method": args.method, "modes": rows, "gains": gains, "versions": versions()}
        if linearity is not None:
            out["static_response"] = linearity
        print(dumps(out))
        return 0
    print(f"{args.model} trunk modes ({args.method}), mapped with sigma = {sigma:g} 1/s")
    print(f"{'mode':6} {'omega_n rad/s':>13} {'omega_n/sigma':>13} {'zeta':>6} {'spring sqrt(k)':>15} {'spring zeta':>12} "
          f"{'lift reached':>12}")
    for r in rows:
        print(f"{r['mode']:6} {r['omega_n_rad_s']:13.2f} {r['omega_n_model']:13.2f} {r['zeta']:6.2f} "
              f"{r['spring_sqrt_k']:15.2f} {r['spring_zeta']:12.2f} {r['lift_transmission']:12.2f}")
    print("lift reached: the share of the mode's lift pattern (the calibration's) that the legs reach in the air; "
          "the springs leave it 1")
    print(f"read-out gains calibrated on this body (H {100 * config.lift_height:g} cm, lift feed-forward "
          f"{config.lift_feedforward:g}, pitch reflex {config.pitch_reflex:g}): "
          + ", ".join(f"{n} {calibrated[n]:.6g} (the config's {getattr(config, n):.6g})" for n in names))
    print(f"run, sweep and compare read these with: {gains['set']}")
    if linearity is not None:
        print("static response by lift (each calibration pattern held 3 s at a fraction of H; the gain a "
              "calibration at that lift would give; feet still loaded):")
        print(f"{'mode':6} {'lift/H':>6} {'angle rad':>10} {'gain':>8} {'feet down':>9}")
        for r in linearity:
            print(f"{r['mode']:6} {r['lift']:6.2f} {r['angle']:10.4f} {r['gain']:8.3f} {r['feet_down']:9d}")
        print("a gain that changes with the lift: the body's static response is not linear, and a gait lifting by H "
              "reads its trunk through another gain than the calibration's (at "
              f"{CALIBRATION_LIFT:g} H); fewer feet down: the angle no longer answers the lift")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from .experiments.compare import CompareConfig, matched_durations, run_compare
    executor = args.executor or "local"
    _check_workers(args, executor)
    settings_given = _episode_settings(args.set, {"model_file": "--model-file"} if args.model_file else None)
    overrides = _model_file(args, {**_config_file(args.config, args.body,
                                                  tuple(SWEEP_DECIDED) + ("omega",) + tuple(settings_given),
                                                  own_body=args.model_file is not None),
                                   **settings_given})
    settings = _run_settings(args)
    duration, slow = matched_durations(args.body, overrides, settings)
    cfg = CompareConfig(body=args.body, param=args.param, start=args.start, stop=args.stop, step=args.step,
                        both_directions=args.both_directions, loop=args.loop, seeds=tuple(args.seed),
                        segment_duration=args.duration if args.duration is not None else duration,
                        slow_duration=args.slow_duration if args.slow_duration is not None else slow,
                        overrides=overrides, reduced_settings=settings,
                        **{k: getattr(args, k) for k in ("fresh_starts", "fresh_duration") if getattr(args, k) is not None})
    run_compare(args.out, cfg, executor=executor, workers=args.workers,
                scheduler=args.scheduler, progress=_progress(args), allow_large=args.allow_large)
    return 0


def cmd_fit(args: argparse.Namespace) -> int:
    from .experiments.executor import EMBODIED_REALTIME, check_size, count
    from .experiments.fit import FitConfig, check_body, parse_knob, run_fit
    from .output.files import check_out_folder
    executor = args.executor or "serial"
    _check_workers(args, executor)
    if args.model_file is not None:
        _check_model_file(args.model_file)
    knobs = tuple(parse_knob(k) for k in args.knob) if args.knob else None
    if knobs is not None and len({k.path for k in knobs}) != len(knobs):
        raise GaitshiftError("--knob: each PATH once (a knob named twice would be searched twice)")
    cfg = FitConfig(body=args.body, model_file=args.model_file, knobs=knobs, trials=args.trials, start=args.start,
                    stop=args.stop, step=args.step, segment_duration=args.duration,
                    slow_duration=args.slow_duration, replicates=args.replicates, loop=args.loop, seed=args.seed,
                    holdout_seed=args.holdout_seed, feedback=args.feedback, batch=args.batch,
                    speed_weight=args.speed_weight, speed_measure=args.speed_measure, duty_weight=args.duty_weight,
                    clearance_weight=args.clearance_weight, inverted_weight=args.inverted_weight,
                    validate_top=args.validate_top,
                    validation_seed=args.validation_seed, reference_draws=args.reference_draws,
                    validation_replicates=args.validation_replicates)
    per_trial = cfg.trial_seconds
    # the trials, the validation of the best few, then the best and the packaged body held out
    validated = min(cfg.validate_top, cfg.trials)
    judged = per_trial * cfg.judging.replicates / cfg.replicates
    total = per_trial * cfg.trials + judged * ((validated if validated > 1 else 0) + 2)
    check_body(cfg)
    check_size(f"the fit: {cfg.trials} trials x {count(per_trial)} s of body time", total, "fit_sim_s",
               args.allow_large, unit=" s", eta_s=total / EMBODIED_REALTIME / max(1, args.workers or 1))
    check_out_folder(args.out, "fit")
    run_fit(args.out, cfg, executor=executor, workers=args.workers, scheduler=args.scheduler,
            progress=_progress(args))
    return 0


def build_parser() -> argparse.ArgumentParser:
    from . import __version__
    p = _Parser(prog="gaitshift", description="CPG gait transitions: reduced ODE models and MuJoCo bodies.")
    p.add_argument("--version", action="version", version=f"gaitshift {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    r = sub.add_parser("reduced", help="one run of a reduced model: gait, v, frequency, phases")
    r.add_argument("model", metavar="{" + ",".join(REDUCED_MODELS) + "}", help="reduced model")
    r.add_argument("--omega", type=_number("--omega", lo=0), help="intrinsic joint speed ω (default: the model's, 1.5)")
    r.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="set a parameter (repeatable)")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.add_argument("--plot", type=_file_name, metavar="PNG", help="write the Fig. 2 style figure (sin θ and footfalls)")
    r.add_argument("--reference", default=None, metavar="LEG",
                   help="leg the relative phases are measured against (default: LF; biped L)")
    _add_time_options(r)
    _allow_large(r)
    r.set_defaults(func=cmd_reduced)

    s = sub.add_parser("sweep", help="continuation sweep of one parameter (and optionally a 2-D map)")
    s.add_argument("model", metavar="{" + ",".join(SWEEP_MODELS) + "}", help="model to sweep")
    s.add_argument("--param", help="swept parameter (default: omega; k for KIK)")
    _add_grid_options(s)
    s.add_argument("--map-param", help="second parameter: one pair of lanes per value (2-D gait map)")
    s.add_argument("--map-from", type=_finite("--map-from"), help="first value of --map-param")
    s.add_argument("--map-to", type=_finite("--map-to"), help="last value of --map-param")
    s.add_argument("--map-step", type=_finite("--map-step"), help="step of --map-param")
    s.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="a fixed parameter (repeatable)")
    s.add_argument("--config", metavar="JSON", help="embodied: fixed settings from the config.json of a run or a fit "
                   "(--set overrides it; the swept parameter, duration and seed come from the sweep)")
    s.add_argument("--model-file", help="embodied: an MJCF to use instead of the packaged body (same names; "
                   "its read-out gains from --config or --set: a fit's best/config.json, or the --set line "
                   "`gaitshift modes BODY --model-file FILE` prints)")
    s.add_argument("--perturbation", type=_number("--perturbation", lo=0, hi=10), default=1e-2,
                   help="std of the Gaussian kick added to each point's start state")
    s.add_argument("--out", required=True, help="output folder (sweep.csv, sweep.json, store/)")
    s.add_argument("--plot", action="store_true", help="also write a figure")
    _add_sweep_run_options(s)
    _add_time_options(s)
    s.set_defaults(func=cmd_sweep)

    st = sub.add_parser("stability", help="standstill eigenvalues and threshold, and where the pronk / hop is stable (numerical Jacobian)")
    st.add_argument("model", metavar="{biped,quadruped}", help="CPG model")
    st.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="set a parameter (repeatable)")
    st.add_argument("--gaits", action="store_true",
                    help="also follow each gait's orbit (Poincare section, Newton) both ways to where it turns "
                         "unstable: the gaits' true bistable ranges (a few minutes)")
    st.add_argument("--workers", type=_number("--workers", lo=1, integer=True), default=None,
                    help="--gaits: processes following the gaits' sides at once (default: the CPU count)")
    st.add_argument("--json", action="store_true", help="print one JSON object")
    st.set_defaults(func=cmd_stability)

    rp = sub.add_parser("reproduce", help="every row of the source's table, with a report")
    rp.add_argument("--out", default="runs/reproduce", help="report folder")
    _add_seed(rp, "seed of every run")
    rp.add_argument("--quick", action="store_true", help="coarser grids (about a third of the time)")
    rp.add_argument("--no-progress", action="store_true", help="no progress bar (bars show only on a terminal)")
    rp.set_defaults(func=cmd_reproduce)

    e = sub.add_parser("run", help="one embodied episode: metrics, trajectory, optional video and recording")
    e.add_argument("model", metavar="{" + ",".join(RUN_MODELS) + "}", help="body")
    e.add_argument("--omega", type=_number("--omega", lo=0), default=RUN_PARSER_DEFAULTS["omega"],
                   help="reduced-unit ω_m (body: σ·ω_m rad/s)")
    e.add_argument("--duration", type=_number("--duration", lo=0, lo_open=True), default=RUN_PARSER_DEFAULTS["duration"],
                   help="simulated seconds")
    _add_seed(e, "seed of the random initial phases")
    e.add_argument("--feedback", choices=FEEDBACK_CHOICES, default=RUN_PARSER_DEFAULTS["feedback"],
                   help="N_i from the trunk's g_x, g_y, ψ (trunk) or from the foot loads (tegotae)")
    e.add_argument("--control-period", type=_number("--control-period", lo=0, lo_open=True),
                   default=RUN_PARSER_DEFAULTS["control_period"],
                   help="s; a whole multiple of the model's timestep")
    e.add_argument("--model-file", help="an MJCF to use instead of the packaged body (same names; its "
                   "read-out gains from --config or --set, e.g. the --set line `gaitshift modes BODY --model-file FILE` "
                   "prints)")
    e.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="episode settings (gains, σ, ...)")
    e.add_argument("--config", metavar="JSON", help="start from the config.json of a run or a fit "
                   "(options and --set given here override it)")
    e.add_argument("--omega-ramp", metavar="FROM:TO:STEP", help="one continuous episode whose ω_m steps "
                   "FROM -> TO by STEP and back down, --duration split evenly (the source's sweep as a film; "
                   "the video names each segment's ω_m and gaits)")
    e.add_argument("--out", default="runs/episode", help="folder for config.json, metrics.json, trajectory.npz")
    e.add_argument("--force", action="store_true", help="replace a run folder that holds another model or configuration")
    e.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    _add_media_options(e)
    e.set_defaults(func=cmd_run)

    rd = sub.add_parser("render", help="video / recording of a saved run, without simulating again")
    rd.add_argument("run_dir", help="the --out folder of a `gaitshift run`")
    _add_media_options(rd)
    rd.set_defaults(func=cmd_render)

    mo = sub.add_parser("modes", help="the body's trunk modes (impulse/step response fits) beside the reduced springs")
    mo.add_argument("model", metavar="{" + ",".join(RUN_MODELS) + "}", help="body")
    mo.add_argument("--method", choices=("lift_step", "torque_impulse"), default="lift_step",
                    help="lift_step (the CPG's forcing channel) or torque_impulse")
    mo.add_argument("--model-file", help="an MJCF to use instead of the packaged body")
    mo.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="episode settings the time mapping and the gains' calibration read (sigma, "
                         "lift_height, lift_feedforward, pitch_reflex) and the config's gains shown beside them")
    mo.add_argument("--linearity", action="store_true",
                    help="also hold each calibration pattern at 0.1-1.0 H and print the trunk's angle, the "
                         "gain a calibration there would give and the feet still down")
    mo.add_argument("--json", action="store_true", help="print one JSON object")
    mo.set_defaults(func=cmd_modes)

    c = sub.add_parser("compare", help="reduced and embodied sweeps on one grid, with a report")
    c.add_argument("body", metavar="{" + ",".join(RUN_MODELS) + "}", help="body (and its reduced model)")
    c.add_argument("--param", choices=("omega",), default="omega", help="swept parameter (the one both models share)")
    _add_grid_options(c)
    c.add_argument("--out", required=True, help="report folder")
    c.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="body settings held fixed")
    c.add_argument("--config", metavar="JSON", help="body settings from the config.json of a run or a fit "
                   "(--set overrides it)")
    c.add_argument("--model-file", help="an MJCF to use instead of the packaged body (same names; its read-out "
                   "gains from --config or --set: a fit's best/config.json, or the --set line `gaitshift modes "
                   "BODY --model-file FILE` prints)")
    # (defaults: CompareConfig's, named in the help; the parser leaves them unset)
    c.add_argument("--fresh-starts", type=_number("--fresh-starts", lo=0, hi=1000, integer=True),
                   help="fresh starts per ω_m (seeds 0..N-1) at five ω_m across the grid, to see whether the body "
                        "stands through a start (issue 13, point 5); 0: none (default: 10)")
    c.add_argument("--fresh-duration", type=_number("--fresh-duration", lo=0, lo_open=True),
                   help="seconds of body time per fresh start (default: 30)")
    _add_sweep_run_options(c)
    for action in c._actions:  # compare: by default the body runs the reduced run's model time
        if action.dest in ("duration", "slow_duration"):
            action.default = None
            action.help = (action.help.split(" (")[0] + " (default: the reduced run's transient + measured "
                           "time in body seconds, (t_transient + t_measure) / σ, at least "
                           + ("20 s)" if action.dest == "duration" else "40 s)"))
    _add_time_options(c)
    for action in c._actions:  # compare: one sweep pair per seed
        if action.dest == "seed":
            action.nargs, action.default = "+", [0]
            action.metavar = "SEED"
            action.help = ("seeds of the random initial phases and perturbations, one sweep pair each (the first "
                           "gives the figures; the report states issue 13's measures for every seed)")
    c.set_defaults(func=cmd_compare)

    f = sub.add_parser("fit", help="search body and controller parameters against the contact-judged measures")
    f.add_argument("body", metavar="{" + ",".join(RUN_MODELS) + "}", help="body")
    f.add_argument("--out", required=True, help="study folder (study.db, trials/, best/body.xml, best/config.json, "
                   "reference.csv, report.md); rerun the same command to resume")
    f.add_argument("--trials", type=_number("--trials", lo=1, integer=True), default=60, help="candidates in all")
    f.add_argument("--model-file", help="your own MJCF body (the names of gaitshift/models/names.py)")
    f.add_argument("--knob", action="append", metavar="PATH=LOW:HIGH[:log]",
                   help="a searched quantity (repeatable; replaces the body's default space): config:FIELD, "
                        "tendon:NAME:stiffness|damping, joint:NAME:stiffness|damping, actuators:PATTERN:kp|kv, "
                        "foot:PATTERN:halfwidth (bar feet along the hip axis)")
    f.add_argument("--from", dest="start", type=_finite("--from"), default=0.2, help="first ω_m of each candidate's sweep")
    f.add_argument("--to", dest="stop", type=_finite("--to"), default=5.0, help="last ω_m")
    f.add_argument("--step", type=_finite("--step"), default=0.4, help="ω_m step (a coarse grid: every trial sweeps it up and down)")
    f.add_argument("--loop", action="store_true",
                   help="each replicate's down sweep continues from its up sweep's end (a hysteresis loop, as compare --loop)")
    f.add_argument("--replicates", type=_number("--replicates", lo=1, integer=True), default=3,
                   help="independent up/down sweeps per candidate")
    f.add_argument("--holdout-seed", type=_number("--holdout-seed", lo=0, hi=MAX_SEED, integer=True), default=1000,
                   help="seed of the held-out replicates the best candidate is judged on")
    f.add_argument("--validate-top", type=_number("--validate-top", lo=1, integer=True), default=8,
                   help="judge the best K trials by training score again on new replicates and report the best "
                        "there (1: the training best)")
    f.add_argument("--validation-seed", type=_number("--validation-seed", lo=0, hi=MAX_SEED, integer=True),
                   default=2000, help="seed of the validation replicates")
    f.add_argument("--validation-replicates", type=_number("--validation-replicates", lo=0, hi=64, integer=True),
                   default=0, help="replicates of the validation and of the held-out judgement (0: --replicates); "
                                   "more pick less luck")
    f.add_argument("--reference-draws", type=_number("--reference-draws", lo=1, hi=64, integer=True), default=5,
                   help="the reduced reference is, per cell, the gait most of this many reduced sweeps (seeds "
                        "0, 1, ...) show (1: seed 0's sweep alone)")
    f.add_argument("--feedback", choices=FEEDBACK_CHOICES, default="trunk", help="feedback of every candidate")
    f.add_argument("--duty-weight", type=_number("--duty-weight", lo=0), default=0.25,
                   help="score weight of the named contact gaits with a foot outside the animal duty range")
    f.add_argument("--clearance-weight", type=_number("--clearance-weight", lo=0), default=0.25,
                   help="score weight of the stepping cells with a foot that lands less than once a stride "
                        "or lifts less than 1 cm")
    f.add_argument("--inverted-weight", type=_number("--inverted-weight", lo=0), default=0.0,
                   help="score weight of the named stepping cells whose feet invert their phases (down while "
                        "the phase swings; 0: reported, unscored)")
    f.add_argument("--speed-weight", type=_number("--speed-weight", lo=0), default=0.0,
                   help="score weight of the trot's shortfall from 1 body length/s (0: speed unscored)")
    f.add_argument("--speed-measure", choices=SPEED_MEASURES, default="mean",
                   help="the trot speed --speed-weight scores: the mean over the trot cells, or each "
                        "replicate's fastest trot cell (the compare report's 'fastest trot')")
    f.add_argument("--batch", type=_number("--batch", lo=1, hi=64, integer=True), default=4,
                   help="candidates proposed and swept together, their lanes stepping in the same batches")
    _add_seed(f, "seed of the sampler and the training replicates")
    _add_sweep_run_options(f)
    for action in f._actions:  # a fit's candidates are swept on shorter holds than a sweep's points
        action.default = {"duration": 12.0, "slow_duration": 24.0}.get(action.dest, action.default)
        if action.dest in ("duration", "slow_duration"):
            action.help = (action.help.split(" (")[0] + " at the body's default σ; a candidate with "
                           "another σ is held default σ / σ times as long, the same model time")
    f.set_defaults(func=cmd_fit)
    return p


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised like a Ctrl-C so that workers are ended and temporaries removed."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise _Terminated()


def _quiet_stdout() -> None:
    """After a closed pipe (``gaitshift reproduce | head -1``): send what is left to /dev/null, so
    the interpreter's final flush does not fail a second time."""
    import os
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass
    except Exception:  # noqa: BLE001 - io.UnsupportedOperation of a replaced stdout
        pass


def _given_options(argv: Sequence[str] | None) -> frozenset[str]:
    """The destinations the command line set itself (a default given explicitly included): the
    same line parsed once more with every default suppressed."""
    aux = build_parser()
    parsers = [aux] + [p for a in aux._actions if isinstance(a, argparse._SubParsersAction)
                       for p in a.choices.values()]
    for p in parsers:
        for action in p._actions:
            action.default = argparse.SUPPRESS
    return frozenset(vars(aux.parse_args(argv)))


def _given(args: argparse.Namespace, dest: str) -> bool:
    """Whether the command line gave ``dest`` itself (``main`` records it), whatever its value."""
    return dest in args.given


def main(argv: Sequence[str] | None = None) -> int:
    import signal
    import threading
    prog = "gaitshift"
    old_term = None
    if threading.current_thread() is threading.main_thread():
        old_term = signal.signal(signal.SIGTERM, _on_sigterm)
    interrupted = None
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        args.given = _given_options(argv)
        prog = f"gaitshift {args.command}"
        _NOTES.clear()
        rc = args.func(args)
        for text in _NOTES:
            print(text, file=sys.stderr)
        return rc
    except UsageError as e:
        print(f"{e.prog}: error: {e}; see {e.prog} --help", file=sys.stderr)
        return 2
    except GaitshiftError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        _quiet_stdout()
        return 141
    except _Terminated:
        interrupted = ("terminated", 143)
    except KeyboardInterrupt:
        interrupted = ("interrupted", 130)
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
    # Outside the except block, so the traceback (and the worker pool its frames hold) is gone:
    # collecting it frees the pool's queues, whose semaphores multiprocessing's resource tracker
    # would otherwise report as leaked at exit.
    import gc
    gc.collect()
    print(f"{prog}: {interrupted[0]}", file=sys.stderr)
    return interrupted[1]


if __name__ == "__main__":
    sys.exit(main())
