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
from typing import Any, Sequence

from .errors import GaitshiftError


EMBODIED_MODELS = ("embodied-quadruped", "embodied-biped")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (argparse prints usage too)
        raise GaitshiftError(f"{self.prog}: {message}")


def _value(text: str) -> Any:
    try:
        v = float(text)
    except ValueError:
        return text
    return v


def _settings(pairs: Sequence[str]) -> dict[str, Any]:
    out = {}
    for pair in pairs:
        if "=" not in pair:
            raise GaitshiftError(f"--set expects NAME=VALUE, got {pair!r}")
        k, v = pair.split("=", 1)
        out[k.strip()] = _value(v.strip())
    return out


def _finite(name: str):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        return v
    return parse


def _run_settings(args: argparse.Namespace):
    from .reduced.simulate import RunSettings
    return RunSettings(t_transient=args.t_transient, t_measure=args.t_measure, dt=args.dt)


def _add_grid_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--from", dest="start", type=_finite("--from"), required=True)
    p.add_argument("--to", dest="stop", type=_finite("--to"), required=True)
    p.add_argument("--step", type=_finite("--step"), required=True)
    p.add_argument("--both-directions", action="store_true", help="also sweep back down from --to")


def _add_sweep_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--executor", choices=("serial", "local", "dask"),
                   help="where lanes run: this process (default for reduced models: one compiled batch), "
                        "local worker processes (default for embodied models), or a Dask cluster")
    p.add_argument("--workers", type=int, help="worker processes / Dask tasks (default: CPU count)")
    p.add_argument("--scheduler", help="Dask scheduler address, with --executor dask")
    p.add_argument("--duration", type=_finite("--duration"), default=20.0,
                   help="embodied: simulated seconds per point (metrics from the second half)")
    p.add_argument("--slow-duration", type=_finite("--slow-duration"), default=40.0,
                   help="embodied: seconds per point below omega 0.9 (slow strides)")


def _add_time_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--t-transient", type=_finite("--t-transient"), default=100.0, help="discarded time (model units)")
    p.add_argument("--t-measure", type=_finite("--t-measure"), default=100.0, help="measured time (model units)")
    p.add_argument("--dt", type=_finite("--dt"), default=0.01, help="RK4 step")
    p.add_argument("--seed", type=int, default=0, help="seed of the random initial phases and perturbations")


def cmd_reduced(args: argparse.Namespace) -> int:
    from .output.files import versions
    from .reduced.models import get_model
    from .reduced.simulate import run_single
    model = get_model(args.model)
    args.reference = args.reference or model.leg_names[0]
    values = _settings(args.set)
    if args.omega is not None:
        values["omega"] = args.omega
    params = model.make_params(**values)
    if args.reference not in model.leg_names:
        raise GaitshiftError(f"unknown leg {args.reference!r} for {model.name}; valid: {', '.join(model.leg_names)}")
    metrics, batch = run_single(model, params, seed=args.seed, settings=_run_settings(args),
                                reference=model.leg_names.index(args.reference))
    if args.plot:
        from .analysis.gait import display_name
        from .output import figures
        from .reduced.simulate import leg_phases
        figures.phases_figure(args.plot, batch.t, leg_phases(model, params, batch.states[0]), model.leg_names,
                              f"{model.name}: {display_name(metrics['gait'])}")
    if args.json:
        print(json.dumps({"model": model.name, "params": dataclasses.asdict(params), "seed": args.seed,
                          **metrics, "versions": versions()}))
    else:
        print(f"{model.name}  {', '.join(f'{k}={v}' for k, v in dataclasses.asdict(params).items())}")
        print(f"gait: {metrics['gait']}   v = {metrics['v']:.4f}   stride frequency = {metrics['stride_frequency']:.4f}")
        if not metrics.get("diverged"):
            print("relative phase: " + "  ".join(f"{n} {metrics[f'phase_{n}']:.3f}" for n in model.leg_names))
            print("duty factor:    " + "  ".join(f"{n} {metrics[f'duty_{n}']:.3f}" for n in model.leg_names))
        if "X_amp" in metrics:
            print(f"hip sway amplitude X_amp = {metrics['X_amp']:.4f}")
    return 0


def _embodied_sweep_job(args: argparse.Namespace, param: str, values: tuple[float, ...],
                        second: tuple[str, tuple[float, ...]] | None) -> tuple[Any, dict[str, Any]]:
    from .experiments.embodied_runner import EmbodiedRunnerSpec
    from .experiments.episode import NUMERIC_FIELDS, make_config
    body = args.model.removeprefix("embodied-")
    overrides = _settings(args.set)
    for name in (param,) + ((second[0],) if second else ()):
        if name not in NUMERIC_FIELDS:
            raise GaitshiftError(f"unknown parameter {name!r} for {args.model}; valid: {', '.join(NUMERIC_FIELDS)}")
    # validate the fixed settings and the grid's ends before any work
    for v in (values[0], values[-1]):
        make_config(model=body, **{**overrides, param: v})
    spec = EmbodiedRunnerSpec(body, segment_duration=args.duration, slow_duration=args.slow_duration,
                              overrides=overrides)
    identity = {"model": args.model, "param": param, "values": values, "second": second,
                "both_directions": args.both_directions, "spec": dataclasses.asdict(spec),
                "seed": args.seed, "perturbation": args.perturbation}
    return spec, identity


def cmd_sweep(args: argparse.Namespace) -> int:
    from .experiments.executor import SweepJob, run_sweep, store_path
    from .experiments.sweep import grid, lanes_for
    from .output.files import ensure_dir, versions, write_csv, write_json
    values = grid(args.start, args.stop, args.step)
    second = None
    if args.map_param:
        if None in (args.map_from, args.map_to, args.map_step):
            raise GaitshiftError("--map-param needs --map-from, --map-to and --map-step")
        second = (args.map_param, grid(args.map_from, args.map_to, args.map_step))
    lanes = lanes_for(values, args.both_directions, second)
    if args.model in EMBODIED_MODELS:
        param = args.param or "omega"
        for name, v in (("--duration", args.duration), ("--slow-duration", args.slow_duration)):
            if not v > 0:
                raise GaitshiftError(f"{name} must be positive, got {v}")
        spec, identity = _embodied_sweep_job(args, param, values, second)
        out = ensure_dir(args.out)
        executor = args.executor or "local"
        is_kik = False
    else:
        spec, identity, param, is_kik = _reduced_sweep_job(args, values, second)
        out = ensure_dir(args.out)
        executor = args.executor or "serial"
    job = SweepJob(spec, param, args.seed, args.perturbation, store_path(out), identity)
    rows = run_sweep(job, lanes, executor=executor, workers=args.workers, scheduler=args.scheduler,
                     progress=not args.no_progress)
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
            figures.speed_figure(out / "speed.png", rows, param, f"{args.model}: v({param})")
    from .analysis.transitions import gait_table
    print("\n".join(gait_table(rows, param)))
    print(f"wrote {out / 'sweep.csv'} ({len(rows)} rows)")
    return 0


def _reduced_sweep_job(args: argparse.Namespace, values: tuple[float, ...],
                       second: tuple[str, tuple[float, ...]] | None) -> tuple[Any, dict[str, Any], str, bool]:
    from .reduced.models import get_model
    from .reduced.simulate import ReducedRunnerSpec
    model = get_model(args.model)
    param = args.param or model.sweep_default
    for name in (param,) + ((second[0],) if second else ()):
        if name not in model.settable_names:
            raise GaitshiftError(f"unknown parameter {name!r} for {model.name}; valid: {', '.join(model.settable_names)}")
    base = model.make_params(**_settings(args.set))
    # check every grid value before any work
    for v in (values[0], values[-1]):
        model.make_params(base, **{param: v})
    if second:
        for v in (second[1][0], second[1][-1]):
            model.make_params(base, **{second[0]: v})
    settings = _run_settings(args)
    # what decides the numbers (not how they are run): a rerun with the same identity resumes
    identity = {"model": model.name, "param": param, "values": values, "second": second,
                "both_directions": args.both_directions, "params": dataclasses.asdict(base),
                "settings": dataclasses.asdict(settings), "seed": args.seed, "perturbation": args.perturbation}
    return ReducedRunnerSpec(model.name, base, settings), identity, param, model.is_kik


def cmd_stability(args: argparse.Namespace) -> int:
    from .analysis import stability
    from .reduced.models import get_model
    model = get_model(args.model)
    if model.is_kik:
        raise GaitshiftError("stability is defined for the CPG models (biped, quadruped), not KIK")
    values = _settings(args.set)
    params = model.make_params(**values)
    n0 = params.m / len(model.leg_names)
    # eigenvalues at the user's omega, else halfway to the resting load (where standstill exists)
    omega = params.omega if "omega" in values and params.omega <= n0 else 0.5 * n0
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
              for f in (0.97, 1.03)) if 0 < threshold < n0 else (None, None)
    if lo is not None:
        out["simulation"] = [dataclasses.asdict(lo), dataclasses.asdict(hi)]
    if args.json:
        print(json.dumps(out))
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
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from .experiments.reproduce import ReproduceConfig, reproduce
    rows = reproduce(args.out, ReproduceConfig(seed=args.seed, quick=args.quick), progress=not args.no_progress)
    counts = {v: sum(r.verdict == v for r in rows) for v in ("reproduced", "not reproduced", "refuted")}
    print(f"report: {Path(args.out) / 'report.md'}   " + ", ".join(f"{n} {k}" for k, n in counts.items()))
    return 0


def _video_options(args: argparse.Namespace):
    from .experiments.media import VideoOptions
    if not args.fps > 0:
        raise GaitshiftError(f"--fps must be positive, got {args.fps:g}")
    if args.width < 1 or args.height < 1:
        raise GaitshiftError(f"--width and --height must be positive, got {args.width}x{args.height}")
    return VideoOptions(fps=args.fps, width=args.width, height=args.height, camera=args.camera,
                        overlay=not args.no_overlay, shadows=args.shadows)


def _add_media_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--video", metavar="MP4|GIF", help="render the episode to a video")
    p.add_argument("--rrd", metavar="RRD", help="save a rerun recording (open it with `rerun FILE`)")
    p.add_argument("--fps", type=_finite("--fps"), default=30.0)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--camera", help="a model camera (default: a free camera tracking the trunk)")
    p.add_argument("--no-overlay", action="store_true", help="no stance/swing boxes in the video")
    p.add_argument("--shadows", action="store_true", help="render shadows (about 5x slower on a CPU)")


def _write_media(args: argparse.Namespace, config: dict[str, Any], traj: dict[str, Any]) -> None:
    from .experiments import media
    if args.video:
        n = media.write_episode_video(args.video, config, traj, _video_options(args))
        print(f"video: {args.video} ({n} frames)")
    if args.rrd:
        media.write_episode_recording(args.rrd, config, traj)
        print(f"recording: {args.rrd} (open with: rerun {args.rrd})")


def cmd_run(args: argparse.Namespace) -> int:
    from .experiments.episode import make_config, run_episode, save
    from .experiments.media import check_outputs
    overrides = _settings(args.set)
    cfg = make_config(model=args.model, omega=args.omega, duration=args.duration, seed=args.seed,
                      feedback=args.feedback, control_period=args.control_period,
                      model_file=args.model_file, **overrides)
    if args.video or args.rrd:  # bad media options fail before the simulation
        check_outputs(dataclasses.asdict(cfg), args.video, args.rrd, _video_options(args))
    result = run_episode(cfg)
    out = save(result, args.out)
    if args.json:
        print(json.dumps(result.metrics, default=float))
    else:
        m = result.metrics
        print(f"{args.model} ω_m={cfg.omega:g} ({cfg.omega_rad_s:.2f} rad/s), {cfg.duration:g} s, seed {cfg.seed}: "
              f"gait {m.get('gait_cpg')} (phases) / {m.get('gait_contacts')} (contacts); "
              f"v = {m.get('forward_speed_m_s') or 0:.3f} m/s; fell: {m['fell']}; saved {out}")
    _write_media(args, dataclasses.asdict(cfg), result.trajectory)
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from .experiments.media import check_outputs, load_run
    if not (args.video or args.rrd):
        raise GaitshiftError("render needs --video and/or --rrd")
    config, traj = load_run(args.run_dir)
    check_outputs(config, args.video, args.rrd, _video_options(args))
    _write_media(args, config, traj)
    return 0


def cmd_modes(args: argparse.Namespace) -> int:
    import math as _m
    from .experiments.episode import MODEL_DEFAULTS
    from .models.body import load_model, measure_modes
    from .models.names import SPECS, model_path
    from .reduced.biped import BipedParams
    from .reduced.quadruped import QuadrupedParams
    if args.model not in SPECS:
        raise GaitshiftError(f"unknown model {args.model!r}; valid: {', '.join(SPECS)}")
    if args.method not in ("lift_step", "torque_impulse"):
        raise GaitshiftError(f"unknown method {args.method!r}; valid: lift_step, torque_impulse")
    model = load_model(args.model_file or str(model_path(args.model)))
    sigma = float(MODEL_DEFAULTS[args.model]["sigma"])
    if args.model == "quadruped":
        q = QuadrupedParams()
        springs = {"roll": (q.k_x, q.gamma_x), "pitch": (q.k_y, q.gamma_y), "twist": (q.k_psi, q.gamma_psi)}
    else:
        b = BipedParams()
        springs = {"roll": (b.k_x, b.gamma_x)}
    modes = measure_modes(model, SPECS[args.model], args.method)
    rows = []
    for name, mode in modes.items():
        k, g = springs[name]
        rows.append({"mode": name, "omega_n_rad_s": mode.omega_n, "omega_n_model": mode.omega_n / sigma,
                     "zeta": mode.zeta, "fit_residual": mode.rms_residual,
                     "spring_sqrt_k": _m.sqrt(k), "spring_zeta": g / (2 * _m.sqrt(k))})
    if args.json:
        print(json.dumps({"model": args.model, "sigma": sigma, "method": args.method, "modes": rows}))
        return 0
    print(f"{args.model} trunk modes ({args.method}), mapped with sigma = {sigma:g} 1/s")
    print(f"{'mode':6} {'omega_n rad/s':>13} {'omega_n/sigma':>13} {'zeta':>6} {'spring sqrt(k)':>15} {'spring zeta':>12}")
    for r in rows:
        print(f"{r['mode']:6} {r['omega_n_rad_s']:13.2f} {r['omega_n_model']:13.2f} {r['zeta']:6.2f} "
              f"{r['spring_sqrt_k']:15.2f} {r['spring_zeta']:12.2f}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from .experiments.compare import CompareConfig, run_compare
    cfg = CompareConfig(body=args.body, param=args.param, start=args.start, stop=args.stop, step=args.step,
                        both_directions=args.both_directions, seed=args.seed, segment_duration=args.duration,
                        slow_duration=args.slow_duration, overrides=_settings(args.set),
                        reduced_settings=_run_settings(args))
    run_compare(args.out, cfg, executor=args.executor or "local", workers=args.workers,
                scheduler=args.scheduler, progress=not args.no_progress)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gaitshift", description="CPG gait transitions: reduced ODE models and MuJoCo bodies.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("reduced", help="one run of a reduced model: gait, v, frequency, phases")
    r.add_argument("model", help="quadruped, biped or kik (or reduced-quadruped, ...)")
    r.add_argument("--omega", type=_finite("--omega"), help="intrinsic joint speed ω")
    r.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="set a parameter (repeatable)")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.add_argument("--plot", metavar="PNG", help="write the Fig. 2 style figure (sin θ and footfalls)")
    r.add_argument("--reference", default=None, metavar="LEG",
                   help="leg the relative phases are measured against (default LF; biped L)")
    _add_time_options(r)
    r.set_defaults(func=cmd_reduced)

    s = sub.add_parser("sweep", help="continuation sweep of one parameter (and optionally a 2-D map)")
    s.add_argument("model", help="reduced-quadruped, reduced-biped, reduced-kik, embodied-quadruped or embodied-biped")
    s.add_argument("--param", help="swept parameter (default: omega; k for KIK)")
    _add_grid_options(s)
    s.add_argument("--map-param", help="second parameter: one pair of lanes per value (2-D gait map)")
    s.add_argument("--map-from", type=_finite("--map-from"))
    s.add_argument("--map-to", type=_finite("--map-to"))
    s.add_argument("--map-step", type=_finite("--map-step"))
    s.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    s.add_argument("--perturbation", type=_finite("--perturbation"), default=1e-2,
                   help="std of the Gaussian kick added to each point's start state")
    s.add_argument("--out", required=True, help="output folder (sweep.csv, sweep.json)")
    s.add_argument("--plot", action="store_true", help="also write a figure")
    _add_sweep_run_options(s)
    _add_time_options(s)
    s.set_defaults(func=cmd_sweep)

    st = sub.add_parser("stability", help="standstill eigenvalues and threshold (numerical Jacobian)")
    st.add_argument("model", help="biped or quadruped")
    st.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    st.add_argument("--json", action="store_true")
    st.set_defaults(func=cmd_stability)

    rp = sub.add_parser("reproduce", help="every row of the source's table, with a report")
    rp.add_argument("--out", default="runs/reproduce", help="report folder (default runs/reproduce)")
    rp.add_argument("--seed", type=int, default=0)
    rp.add_argument("--quick", action="store_true", help="coarser grids (about a third of the time)")
    rp.add_argument("--no-progress", action="store_true")
    rp.set_defaults(func=cmd_reproduce)
    e = sub.add_parser("run", help="one embodied episode: metrics, trajectory, optional video and recording")
    e.add_argument("model", help="quadruped or biped")
    e.add_argument("--omega", type=_finite("--omega"), default=1.5, help="reduced-unit ω_m (body: σ·ω_m rad/s)")
    e.add_argument("--duration", type=_finite("--duration"), default=20.0, help="simulated seconds")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--feedback", default="trunk", help="trunk (g_x, g_y, ψ from the trunk) or tegotae (foot loads)")
    e.add_argument("--control-period", type=_finite("--control-period"), default=0.01, help="s; a multiple of the timestep")
    e.add_argument("--model-file", help="an MJCF to use instead of the packaged body (same names)")
    e.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="episode settings (gains, σ, ...)")
    e.add_argument("--out", default="runs/episode", help="folder for config.json, metrics.json, trajectory.npz")
    e.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    _add_media_options(e)
    e.set_defaults(func=cmd_run)

    rd = sub.add_parser("render", help="video / recording of a saved run, without simulating again")
    rd.add_argument("run_dir")
    _add_media_options(rd)
    rd.set_defaults(func=cmd_render)

    mo = sub.add_parser("modes", help="the body's trunk modes (impulse/step response fits) beside the reduced springs")
    mo.add_argument("model", help="quadruped or biped")
    mo.add_argument("--method", default="lift_step", help="lift_step (the CPG's forcing channel) or torque_impulse")
    mo.add_argument("--model-file")
    mo.add_argument("--json", action="store_true")
    mo.set_defaults(func=cmd_modes)

    c = sub.add_parser("compare", help="reduced and embodied sweeps on one grid, with a report")
    c.add_argument("body", help="quadruped or biped")
    c.add_argument("--param", default="omega")
    _add_grid_options(c)
    c.add_argument("--out", required=True)
    c.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="body settings held fixed")
    _add_sweep_run_options(c)
    _add_time_options(c)
    c.set_defaults(func=cmd_compare)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except GaitshiftError as e:
        print(f"gaitshift: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gaitshift: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
