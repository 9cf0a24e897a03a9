"""Agreement against trot speed over several quadruped compare reports: where a body stands on the
trade between the reduced model's gait map and the speed of an animal of its size.

    python tools/frontier.py runs/cmp_* --x hip_amplitude --hue sigma --out docs/frontier.png

Each argument is a ``gaitshift compare quadruped ... --seed ...`` folder. One point per folder: the
contact-judged agreement (mean over its seeds and both directions, with the range of the single
seed-directions as a bar) against the fastest trot (body lengths / s, over its seeds), marked by
the values of two ``--set`` settings of that compare (the packaged value where it set none). The
numbers come from each folder's ``summary.json`` and ``sweep.csv`` tables, as the report's do. Also
prints them as a table, with how often the contact gait is the CPG gait (mean over seeds). The PNG is written under a temporary name and then renamed.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import sys
from pathlib import Path


def point(folder: Path, x: str, hue: str) -> dict[str, float]:
    """One compare folder's agreement (mean, min, max over seeds x directions) and fastest trot."""
    from gaitshift.experiments.compare import seed_dir
    from gaitshift.experiments.episode import EpisodeConfig
    path = folder / "summary.json"
    if not path.is_file():
        raise ValueError(f"frontier: {folder} has no summary.json; give folders written by gaitshift compare")
    summary = json.loads(path.read_text())
    cfg = summary["config"]
    if cfg.get("body") != "quadruped":
        raise ValueError(f"frontier: {folder} compares the {cfg.get('body')}; give quadruped compares")
    default = EpisodeConfig(model="quadruped")
    values = {k: float(cfg["overrides"].get(k, getattr(default, k))) for k in (x, hue)}
    ag = [v["agreement_contacts"][d] for v in summary["seeds"].values() for d in ("up", "down")
          if v["agreement_contacts"][d] is not None]  # a one-way compare sweeps one direction
    sweeps = [seed_dir(folder, s, cfg["seeds"][0]) / "embodied" / "sweep.csv" for s in cfg["seeds"]]
    trot = [float(r["forward_speed_body_lengths_s"]) for p in sweeps
            for r in csv.DictReader(p.open()) if r["gait_contacts"] == "trot" and r["fell"] == "False"]
    same = [v["contacts_match_cpg"]["fraction"] for v in summary["seeds"].values()]
    return dict(values, agreement=sum(ag) / len(ag), lo=min(ag), hi=max(ag), trot=max(trot, default=0.0),
                same=sum(same) / len(same), seeds=len(cfg["seeds"]))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="+", type=Path, help="gaitshift compare quadruped report folders")
    p.add_argument("--x", default="hip_amplitude", help="the setting that labels each point (default: hip_amplitude)")
    p.add_argument("--hue", default="sigma", help="the setting that colours each point (default: sigma)")
    p.add_argument("--out", required=True, type=Path, help="PNG to write")
    args = p.parse_args(argv)
    from gaitshift.experiments.episode import EpisodeConfig
    for name in (args.x, args.hue):
        if not hasattr(EpisodeConfig(model="quadruped"), name):
            print(f"frontier: {name!r} is not an episode setting; name one of gaitshift run --set's", file=sys.stderr)
            return 2
    if not args.out.parent.is_dir():
        print(f"frontier: no folder {args.out.parent}; create it or choose another --out", file=sys.stderr)
        return 2
    try:
        pts = sorted((point(f, args.x, args.hue) for f in args.folders), key=lambda q: (q[args.hue], q[args.x]))
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    print(f"| {args.hue} | {args.x} | agreement by contacts, mean (range) | fastest trot, BL/s "
          "| contact gait = CPG gait | seeds |")
    print("|---|---|---|---|---|---|")
    for q in pts:
        print(f"| {q[args.hue]:g} | {q[args.x]:g} | {q['agreement']:.2f} ({q['lo']:.2f}-{q['hi']:.2f}) | "
              f"{q['trot']:.2f} | {100 * q['same']:.0f} % | {q['seeds']} |")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    hues = sorted({q[args.hue] for q in pts})
    cmap = plt.get_cmap("viridis")
    for i, h in enumerate(hues):
        row = [q for q in pts if q[args.hue] == h]
        col = cmap(i / max(1, len(hues) - 1))
        ax.errorbar([q["trot"] for q in row], [q["agreement"] for q in row],
                    yerr=[[q["agreement"] - q["lo"] for q in row], [q["hi"] - q["agreement"] for q in row]],
                    fmt="o-", color=col, capsize=3, label=f"{args.hue} {h:g}")
        for q in row:
            ax.annotate(f"{q[args.x]:g}", (q["trot"], q["agreement"]), textcoords="offset points", xytext=(5, 4),
                        fontsize=8, color=col)
    ax.axhline(0.8, color="0.5", lw=0.8, ls="--")
    ax.axvline(1.0, color="0.5", lw=0.8, ls="--")
    ax.set_xlabel("fastest trot (body lengths / s, by contacts)")
    ax.set_ylabel("agreement with the reduced model, by contacts")
    ax.set_title(f"quadruped: gait map against speed (labels: {args.x})", fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    tmp = args.out.with_name(f".{args.out.name}.tmp{os.getpid()}.png")
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
