"""The paper's own figures (Tables II-IV of APPATT) beside ours (issue 14 point 4).

The paper's instances are its own maps; ours are look-alikes drawn by :mod:`bench.worlds`
(same environments, obstacle counts and map sizes, not the same obstacles). So the
kilometres of the two cannot be compared one by one. What can be compared is how each
method ranks on an instance: the paper's SETG-TG (DETG-TG in Table IV) against the best of
its baselines there, and ours against the best of the same baselines on our worlds, both as
the ratio *method / best baseline* (below 1: the method is the shorter).
:func:`comparison` renders that per instance, with both sets of times, and one sentence on
where we are better and where not.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from bench.table_text import fmt, md_table, median

__all__ = ["PAPER", "comparison"]

#: Per suite: the paper's planners (our names), then per instance (length km, CPU s) each.
#: Table II (general environments), Table III (mazes: SETG-TG only) and Table IV
#: (completely unknown environments), transcribed from the paper.
PAPER: Mapping[str, tuple[tuple[str, ...], Mapping[str, tuple[tuple[float, float], ...]]]] = {
    "static": (("a*", "prm", "rrt", "vfh", "setg-tg"), {
        "C1": ((165, 0.093), (139.92, 6.173), (184.19, 0.069), (138.67, 0.600), (126.89, 0.016)),
        "C2": ((165, 0.063), (136.82, 4.746), (169.85, 0.044), (138.40, 1.017), (131.87, 0.002)),
        "C3": ((165, 0.054), (184.42, 8.823), (137.77, 0.121), (153.23, 1.017), (125.34, 0.011)),
        "C4": ((173, 0.051), (180.35, 9.188), (159.30, 0.113), (162.72, 1.269), (126.47, 0.019)),
        "C5": ((165, 0.063), (189.73, 8.367), (157.01, 0.075), (128.79, 1.081), (131.55, 0.039)),
        "C6": ((167, 0.056), (185.69, 9.008), (165.58, 0.287), (155.65, 1.052), (125.24, 0.033)),
        "C7": ((217, 0.084), (197.38, 5.770), (283.66, 0.487), (203.81, 1.340), (178.34, 0.015)),
        "C8": ((217, 0.063), (198.69, 5.434), (211.37, 0.240), (199.61, 1.651), (175.82, 0.014)),
        "C9": ((154, 0.047), (251.03, 4.872), (119.93, 0.227), (149.50, 1.293), (133.45, 0.014)),
        "C10": ((194, 0.061), (186.38, 5.155), (211.85, 0.447), (237.55, 1.836),
                (177.39, 0.010)),
        "C11": ((365, 0.639), (296.98, 4.881), (366.49, 0.074), (362.31, 1.655),
                (286.83, 0.002)),
        "C12": ((365, 0.495), (309.70, 4.394), (403.21, 0.102), (340.75, 1.880),
                (310.79, 0.004)),
        "C13": ((367, 0.343), (370.28, 8.963), (302.13, 0.161), (350.64, 1.858),
                (274.88, 0.022)),
        "C14": ((365, 0.390), (331.37, 9.013), (412.21, 0.457), (350.11, 1.782),
                (301.10, 0.034)),
        "C15": ((365, 0.481), (365.53, 10.477), (341.43, 0.838), (386.55, 2.234),
                (275.02, 0.050)),
        "C16": ((365, 0.409), (350.89, 8.623), (332.69, 0.406), (426.19, 2.503),
                (303.50, 0.054)),
        "C17": ((365, 0.464), (294.12, 5.886), (420.76, 0.857), (618.52, 2.478),
                (278.84, 0.018)),
        "C18": ((365, 0.459), (292.65, 5.932), (368.02, 0.694), (305.08, 1.507),
                (277.39, 0.008)),
        "C19": ((344, 0.460), (326.74, 5.908), (466.63, 0.463), (390.58, 1.949),
                (313.53, 0.018)),
        "C20": ((190, 0.173), (166.80, 6.614), (359.33, 0.827), (416.23, 2.054),
                (155.90, 0.012)),
    }),
    "maze": (("setg-tg",), {
        "C21": ((154.50, 0.026),), "C22": ((168.81, 0.041),), "C23": ((106.26, 0.014),),
        "C24": ((271.02, 0.022),), "C25": ((235.18, 0.061),), "C26": ((275.10, 0.108),),
    }),
    "unknown": (("rrtrw", "vfh", "detg-tg"), {
        "C30": ((177.47, 2.79), (154.36, 6.24), (132.98, 6.22)),
        "C31": ((222.63, 4.40), (147.11, 10.72), (135.04, 7.13)),
        "C32": ((278.82, 3.48), (147.06, 7.59), (114.02, 1.68)),
    }),
}

#: Which of our planners stands for the paper's method (the last of its planners) in each
#: suite: the paper's method has no fallback, so ours is SETG-TG alone; Table IV's is DETG-TG.
_OURS = {"static": "setg-tg alone", "maze": "setg-tg alone", "unknown": "detg-tg"}


def _shortest(lengths: Mapping[str, float]) -> tuple[str, float]:
    """The planner with the shortest finite length, and that length."""
    name = min(lengths, key=lambda p: lengths[p])
    return name, lengths[name]


def comparison(suite: str, rows: Sequence[Mapping[str, Any]]) -> str:
    """The paper's figures beside ours for ``suite`` (``static``, ``maze`` or ``unknown``).

    ``rows`` are :func:`bench.tables.run_task` rows (one per instance, seed and planner:
    ``instance``, ``seed``, ``planner``, ``ok``, ``length_km``, ``time_ms``, ``ratio``).
    Our method's ratio to the best baseline is taken seed by seed, over the baselines that
    found a route on that seed, and its median is shown (a median of lengths would mix
    seeds where a baseline failed). Returns '' for a suite the paper has no table for (its
    pop-up results are prose).
    """
    if suite not in PAPER:
        return ""
    names, table = PAPER[suite]
    ours_name, paper_name = _OURS[suite], names[-1]
    mine: dict[str, dict[int, dict[str, Mapping[str, Any]]]] = {}
    for r in rows:
        mine.setdefault(str(r["instance"]), {}).setdefault(int(r["seed"]), {})[
            str(r["planner"])] = r
    insts = [i for i in table if i in mine]
    if not insts:
        return ""
    baselines = list(names[:-1])
    body: list[list[str]] = []
    paper_wins, our_wins, our_losses, worst_opt = 0, 0, [], -math.inf
    for inst in insts:
        paper = dict(zip(names, table[inst], strict=True))
        seeds = mine[inst]
        runs = [by[ours_name] for by in seeds.values() if ours_name in by]
        found = [r for r in runs if r["ok"]]
        o_len = median(float(r["length_km"]) for r in found)
        o_ms = median(float(r["time_ms"]) for r in runs)
        o_opt = median(float(r["ratio"]) for r in found)
        worst_opt = max(worst_opt, o_opt)
        p_len, p_s = paper[paper_name]
        cells = [inst, fmt(p_len, 2), fmt(p_s * 1000.0, 0)]
        if baselines:
            pb, pv = _shortest({n: paper[n][0] for n in baselines})
            p_rel = p_len / pv
            rel, best_by = [], []
            for by in seeds.values():
                mine_run = by.get(ours_name)
                others = {n: float(by[n]["length_km"]) for n in baselines
                          if n in by and by[n]["ok"]}
                if mine_run is None or not mine_run["ok"] or not others:
                    continue
                name, length = _shortest(others)
                rel.append(float(mine_run["length_km"]) / length)
                best_by.append(name)
            o_rel = median(rel)
            ob = max(best_by, key=best_by.count) if best_by else "-"  # first of the most
            paper_wins += p_rel <= 1.0
            if o_rel <= 1.0:
                our_wins += 1
            else:
                our_losses.append(f"{inst} ({o_rel:.3f}, mostly {ob})")
            seeds_text = f"{len(rel)} seed{'' if len(rel) == 1 else 's'}"
            cells += [f"{pb} {fmt(pv, 2)}", fmt(p_rel, 3), fmt(o_len, 2),
                      f"{ob} (best on most of {seeds_text})", fmt(o_rel, 3)]
        else:
            cells += [fmt(o_len, 2)]
        cells += [fmt(o_opt, 3), fmt(o_ms, 1)]
        body.append(cells)
    method = "DETG-TG" if suite == "unknown" else "SETG-TG"
    header = ["Instance", f"paper {method} km", f"paper {method} ms"]
    if baselines:
        header += ["paper best baseline km", f"paper {method} / best",
                   f"ours {method} km", "ours best baseline", f"ours {method} / best"]
    else:
        header += [f"ours {method} km"]
    header += [f"ours {method} / optimum", f"ours {method} ms"]
    alone = " (no fallback)" if method == "SETG-TG" else ""
    if baselines:
        where = ("; longer on " + ", ".join(our_losses)) if our_losses else ""
        sentence = (f"The paper's {method} is the shortest of its planners on {paper_wins} of "
                    f"{len(insts)} instances; ours{alone} is on {our_wins} of {len(insts)} "
                    f"(median over the seeds where a baseline found a route, against "
                    f"{', '.join(baselines)}{where}).")
    else:
        sentence = (f"The paper gives its {method} alone here. Ours{alone} stays within "
                    f"{worst_opt:.3f} of the optimum on every instance (median over seeds); its "
                    f"kilometres are on our look-alike maps, not the paper's.")
    title = {"static": "Table II", "maze": "Table III", "unknown": "Table IV"}[suite]
    return (f"\n**{title}: the paper's figures beside ours** (the paper's maps are its own, "
            f"ours look-alikes: compare the ratios, not the kilometres)\n\n"
            + md_table(header, body) + "\n\n" + sentence + "\n")
