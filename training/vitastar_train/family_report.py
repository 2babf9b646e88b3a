"""The per-family validation table of one learned guidance against the constant-guidance weighted
A* and plain A*, from the JSON of ``evaluate --baseline``:

    python -m vitastar_train.evaluate --data DATA --split val --model vit=../models/vit.onnx \
        --model wastar=const:0.5 --baseline wastar --out eval/families_val.json
    python -m vitastar_train.family_report eval/families_val.json --model vit --baseline wastar \
        --out eval/families_val.txt

One row per (family, shape) group: problems, success of each planner, expansions relative to plain
A* (summed over the problems), the model's expansions relative to the baseline's (problems both
solved), the mean cost / optimal of the shortened paths and of the search's own paths, and whether
the model meets the target: at most ``--target`` (0.8) of the baseline's expansions at an equal or
lower mean cost.

With ``--sweep LABEL=FILE`` (repeatable) it writes instead the pooled per-shape tables of several
such runs side by side (the same maps under different ``--alpha`` or ``--shorten``): the model's
Hmean of the shortened paths, its expansions relative to plain A*, its mean cost / optimal and its
expansions relative to the baseline, one row per run; the table the defaults are chosen on
(``eval/families_defaults_val.txt``). Exit codes: 0 done, 1 bad input.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path


def rows(res: dict, model: str, baseline: str, target: float, pooled: bool = False) -> list[dict]:
    """The table's rows: one per (family, shape) group, or with ``pooled`` one per shape (all
    families) and the 32x32 MP classes."""
    out = []
    for label, g in res["groups"].items():
        if label.startswith(("all_", "mp_")) != pooled:
            continue
        m, b, a = g[model], g[baseline], g["astar"]
        vs = m["vs_baseline"]
        out.append(dict(
            group=label, problems=m["problems"], maps=m["maps"],
            success=(m["success"], b["success"], a["success"]),
            exp_vs_astar=(m["expansions_vs_astar"], b["expansions_vs_astar"]),
            exp_vs_baseline=vs["expansions"],
            cost=(m["mean_cost_ratio"], b["mean_cost_ratio"]),
            search_cost=(m["search_path"]["mean_cost_ratio"], b["search_path"]["mean_cost_ratio"]),
            meets=bool(vs["expansions"] <= target and vs["mean_cost_ratio"] <= 1.0 + 1e-9),
        ))
    return out


def table(rs: list[dict], model: str, baseline: str, target: float, preamble: list[str],
          pooled: list[dict] = ()) -> str:
    head = (f"| group | maps | problems | success % {model} / {baseline} / A* | expansions vs A*: {model}, {baseline} "
            f"| {model} / {baseline} expansions | cost / optimal: {model}, {baseline} "
            f"| search path cost / optimal: {model}, {baseline} | <= {target} x at <= cost |")
    lines = [*preamble, head, "|---|---:|---:|---|---|---:|---|---|---|"]
    for r in rs:
        lines.append(
            f"| {r['group']} | {r['maps']} | {r['problems']} | {r['success'][0]:.0f} / {r['success'][1]:.0f} / "
            f"{r['success'][2]:.0f} | {r['exp_vs_astar'][0]:.3f}, {r['exp_vs_astar'][1]:.3f} | "
            f"{r['exp_vs_baseline']:.3f} | {r['cost'][0]:.4f}, {r['cost'][1]:.4f} | "
            f"{r['search_cost'][0]:.4f}, {r['search_cost'][1]:.4f} | {'yes' if r['meets'] else 'no'} |")
    met = sum(r["meets"] for r in rs)
    lines.append("")
    lines.append(f"{model} meets the target on {met} of {len(rs)} groups.")
    if pooled:
        lines += ["", "Every family of a shape pooled (and the 32x32 MP classes):", "", lines[len(preamble)],
                  lines[len(preamble) + 1]]
        lines += [line for line in table(pooled, model, baseline, target, []).splitlines()[2:] if line.startswith("|")]
    return "\n".join(lines) + "\n"


SWEEP_CELLS = (
    ("Hmean (shortened paths)", lambda m: f"{m['hmean']:.1f}"),
    ("expansions / A*'s", lambda m: f"{m['expansions_vs_astar']:.3f}"),
    ("mean cost / optimal", lambda m: f"{m['mean_cost_ratio']:.4f}"),
    ("expansions / the baseline's", lambda m: f"{m['vs_baseline']['expansions']:.3f}"),
)


def sweep(runs: list[tuple[str, dict]], model: str) -> str:
    """The pooled groups (every family of a shape, and the MP classes) of several runs, one table
    per quantity of ``SWEEP_CELLS``, one row per run."""
    groups = [g for g in runs[0][1]["groups"] if g.startswith(("all_", "mp_"))]
    lines = []
    for title, cell in SWEEP_CELLS:
        lines += [f"{model} {title}:", "", "| run | " + " | ".join(groups) + " |",
                  "|---|" + "---:|" * len(groups)]
        for label, res in runs:
            lines.append(f"| {label} | " + " | ".join(cell(res["groups"][g][model]) for g in groups) + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path, nargs="?", help="JSON written by evaluate --baseline")
    ap.add_argument("--sweep", action="append", default=[], metavar="LABEL=FILE",
                    help="instead of one run's table, the pooled tables of several runs (repeatable)")
    ap.add_argument("--model", default="vit", help="the learned planner's name in the JSON (default vit)")
    ap.add_argument("--baseline", default="wastar", help="the baseline's name (default wastar)")
    ap.add_argument("--target", type=float, default=0.8,
                    help="most expansions relative to the baseline that meet the target (default 0.8)")
    ap.add_argument("--data-command", action="append", default=[], metavar="CMD",
                    help="the command that generated the data, stated above the table (repeatable)")
    ap.add_argument("--out", type=Path, help="write the table here too")
    args = ap.parse_args(argv)
    if args.sweep:
        runs = []
        for spec in args.sweep:
            label, sep, path = spec.partition("=")
            if not sep:
                print(f"error: --sweep takes LABEL=FILE, got {spec!r}", file=sys.stderr)
                return 1
            res = json.loads(Path(path).read_text())
            if args.model not in res["models"] or "vs_baseline" not in next(iter(res["groups"].values()))[args.model]:
                print(f"error: {path} has no model {args.model!r} compared with a baseline", file=sys.stderr)
                return 1
            runs.append((label, res))
        preamble = [f"Data: `{c}`" for c in args.data_command]
        preamble += [f"{label}: `{res.get('command', '?')}`" for label, res in runs]
        preamble += ["Table: `python -m vitastar_train.family_report "
                     f"{shlex.join(sys.argv[1:] if argv is None else argv)}`", ""]
        text = "\n".join(preamble) + "\n" + sweep(runs, args.model)
        print(text, end="")
        if args.out:
            args.out.write_text(text)
        return 0
    if args.results is None:
        ap.error("a results JSON or --sweep is needed")
    res = json.loads(args.results.read_text())
    for name in (args.model, args.baseline):
        if name not in res["models"]:
            print(f"error: {name!r} is not a model of {args.results} ({', '.join(res['models'])})", file=sys.stderr)
            return 1
    first = next(iter(res["groups"].values()))
    if "vs_baseline" not in first[args.model] or first[args.model]["vs_baseline"]["baseline"] != args.baseline:
        print(f"error: {args.results} has no comparison with {args.baseline!r} (run evaluate --baseline "
              f"{args.baseline})", file=sys.stderr)
        return 1
    preamble = [f"Data: `{c}`" for c in args.data_command]
    preamble += [f"Evaluation: `{res.get('command', '?')}` (data {res['data']}, split {res['split']}, "
                 f"alpha {res['alpha']}, shortening lookahead {res['shorten']})",
                 "Table: `python -m vitastar_train.family_report "
                 f"{shlex.join(sys.argv[1:] if argv is None else argv)}`",
                 ""]
    text = table(rows(res, args.model, args.baseline, args.target), args.model, args.baseline, args.target,
                 preamble, rows(res, args.model, args.baseline, args.target, pooled=True))
    print(text, end="")
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
