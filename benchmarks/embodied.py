"""Closed-loop embodied episode speed vs a bare mj_step loop on the same model, same run.

    python benchmarks/embodied.py [--duration 20] [--repeats 5] [--model quadruped]

Reports physics steps per second (median of the repeats, interleaved so machine load hits both):
- closed loop: run_episode() of a trot (omega_m 1.5), control every 5 physics steps, whole call
  (model compile, loop, metrics);
- bare Python loop, replay: ``mujoco.mj_step(model, data)`` one step at a time, replaying the
  closed loop's own recorded ctrl (one array copy per control period): the same motion and
  contacts, so the same physics cost, without the controller. This is the baseline of the goal
  (closed loop >= 0.8 of it);
- bare Python loop, standing: the same loop from the home pose with ctrl held (fewer contact
  events than a gait, so faster physics: a looser, also reported, reference);
- bare C loop: one ``mujoco.mj_step(model, data, nstep=n)`` while standing (the floor).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import time

import mujoco

from gaitshift.experiments.episode import EpisodeConfig, run_episode
from gaitshift.models.names import model_path


def bare_replay(model: mujoco.MjModel, ctrl, nsub: int) -> float:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    n = (len(ctrl) - 1) * nsub
    t = time.perf_counter()
    for k in range(len(ctrl) - 1):
        data.ctrl[:] = ctrl[k]
        for _ in range(nsub):
            mujoco.mj_step(model, data)
    return n / (time.perf_counter() - t)


def bare_python(model: mujoco.MjModel, n: int) -> float:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    t = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    return n / (time.perf_counter() - t)


def bare_c(model: mujoco.MjModel, n: int) -> float:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    t = time.perf_counter()
    mujoco.mj_step(model, data, nstep=n)
    return n / (time.perf_counter() - t)


def closed_loop(cfg: EpisodeConfig, n: int) -> float:
    t = time.perf_counter()
    run_episode(cfg)
    return n / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default="quadruped", choices=("quadruped", "biped"))
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    model = mujoco.MjModel.from_xml_path(str(model_path(a.model)))
    n = int(round(a.duration / model.opt.timestep))
    cfg = EpisodeConfig(model=a.model, omega=1.5 if a.model == "quadruped" else 2.0,
                        duration=a.duration, record=True)
    res = {"closed_loop": [], "bare_replay": [], "bare_python": [], "bare_c": []}
    ctrl = run_episode(cfg).trajectory["ctrl"]     # warm-up, and the ctrl sequence to replay
    nsub = int(round(cfg.control_period / model.opt.timestep))
    for _ in range(a.repeats):
        res["closed_loop"].append(closed_loop(dataclasses.replace(cfg, record=False), n))
        res["bare_replay"].append(bare_replay(model, ctrl, nsub))
        res["bare_python"].append(bare_python(model, n))
        res["bare_c"].append(bare_c(model, n))
    med = {k: statistics.median(v) for k, v in res.items()}
    out = {"model": a.model, "steps": n, "repeats": a.repeats, "median_steps_per_s": med,
           "ratio_closed_vs_bare_replay": med["closed_loop"] / med["bare_replay"],
           "ratio_closed_vs_bare_python": med["closed_loop"] / med["bare_python"],
           "ratio_closed_vs_bare_c": med["closed_loop"] / med["bare_c"],
           "control_period_s": cfg.control_period, "mujoco": mujoco.__version__}
    if a.json:
        print(json.dumps(out, indent=2))
        return
    print(f"{a.model}: {n} physics steps, median of {a.repeats}")
    for k, v in med.items():
        print(f"  {k:<12} {v:>10.0f} steps/s")
    print(f"  closed loop / bare replay loop = {out['ratio_closed_vs_bare_replay']:.2f} (goal >= 0.8)")
    print(f"  closed loop / bare standing    = {out['ratio_closed_vs_bare_python']:.2f}")
    print(f"  closed loop / bare C loop      = {out['ratio_closed_vs_bare_c']:.2f}")


if __name__ == "__main__":
    main()
