"""The targets of the benchmark issue, measured: each gives a verdict (met, missed, or not
measured in this run) and a sentence with the numbers, and where it is missed, where and
what the measurements say about why.
"""

from __future__ import annotations

import dataclasses
import re

from bench.paper_reference import PAPER_RATIOS
from bench.report_tables import by_dataset, keyed, ratios


@dataclasses.dataclass
class Verdict:
    target: str
    met: bool | None  # None: not measured in this run
    detail: str

    def markdown(self) -> str:
        mark = {True: "**met**", False: "**missed**", None: "**not measured in this run**"}[self.met]
        return f"* {self.target}: {mark}" + "".join(f"\n  * {sentence}" for sentence in _sentences(self.detail))


def _sentences(text: str) -> list[str]:
    """A detail's sentences, one sub-bullet each (a verdict in one 600-character bullet is not
    read). The details are written here, so a full stop before a space and a capital or a digit
    ends a sentence ("1.5×" and "e.g." never stand so)."""
    return [part for part in re.split(r"(?<=\.)\s+(?=[A-Z0-9])", text.strip()) if part]


def paper_span(method: str, index: int) -> str:
    """The paper's range of ratio `index` (time % Bunyk, time % ZSweep, memory % Bunyk,
    memory % ZSweep) of ME or EME over its Tables 3-7."""
    which = ("me", "eme").index(method)
    return _span(row[which][index] for sizes in PAPER_RATIOS.values() for row in sizes.values())


def paper_cases(results: dict) -> dict[str, list[dict]]:
    return {title: cases for title, cases in by_dataset(results["cases"]).items() if title in PAPER_RATIOS}


def _span(values) -> str:
    values = list(values)
    low, high = min(values), max(values)
    return f"{low:.0f}%" if round(low) == round(high) else f"{low:.0f}–{high:.0f}%"


def _where(items) -> str:
    return ", ".join(f"{title} {size}² ({value:.0f}%)" for title, size, value in items)


def _ratio_rows(grouped, method: str, index: int):
    """(title, size, ratio %) of `method` for ratios()[index] over every paper case."""
    return [
        (title, size, mine[index])
        for title, cases in grouped.items()
        for size in sorted({c["size"] for c in cases})
        if (mine := ratios(cases, size, method)) is not None
    ]


def _size_trend(rows) -> str:
    """Whether a ratio is worst at the small or the large images: fixed per-image cost
    against per-step cost."""
    sizes = sorted({size for _, size, _ in rows})
    if len(sizes) < 2:
        return ""
    mean = {s: sum(v for _, size, v in rows if size == s) / sum(1 for _, size, _ in rows if size == s) for s in sizes}
    small, large = mean[sizes[0]], mean[sizes[-1]]
    trend = (
        "largest at small images, where the work that does not grow with the rays (projecting the boundary, "
        "setting up per view and transfer function) weighs most"
        if small > large
        else "largest at large images: the cost per cell step itself is higher"
    )
    return f" The excess is {trend} (mean {small:.0f}% at {sizes[0]}², {large:.0f}% at {sizes[-1]}²)."


NAMES = {"me": "ME", "eme": "EME", "bunyk": "Bunyk", "zsweep": "ZSweep"}


def _pairs(grouped, method: str, other: str):
    """(title, size, case of `method`, case of `other`) wherever both ran."""
    return [
        (title, s, by_key[(method, s)], by_key[(other, s)])
        for title, by_key in ((title, keyed(cases)) for title, cases in grouped.items())
        for s in sorted({size for _, size in by_key})
        if (method, s) in by_key and (other, s) in by_key
    ]


def _steps_rate(grouped, method: str, other: str) -> str:
    rates = [100 * a["cell_steps_per_s"] / b["cell_steps_per_s"] for _, _, a, b in _pairs(grouped, method, other)]
    return f" {NAMES[method]} makes {_span(rates)} of {NAMES[other]}'s cell steps per second." if rates else ""


def _within_spread(grouped, method: str, other: str, over, limit: float) -> str:
    """How many of the cases over `limit` the repeated runs' spread reaches back under."""
    cases = {(t, s): (a, b) for t, s, a, b in _pairs(grouped, method, other)}
    if all(a["repeat"] == 1 for a, _ in cases.values()):
        return " One run per case: these ratios carry the machine's noise."
    reach = [r for r in over if 100 * cases[r[:2]][0]["render_s"]["min"] / cases[r[:2]][1]["render_s"]["max"] <= limit]
    return f" {len(reach)} of them within the spread of the repeated runs (fastest against slowest)." if reach else ""


def eme_memory(grouped) -> Verdict:
    target = f"EME's memory at most 30% of Bunyk's on every paper dataset and size (the paper: {paper_span('eme', 2)})"
    rows = _ratio_rows(grouped, "eme", 2)
    if not rows:
        return Verdict(target, None, "Bunyk and EME were not both run on a paper dataset.")
    over = [r for r in rows if r[2] > 30]
    detail = f"EME's structures are {_span(r[2] for r in rows)} of Bunyk's on {len(rows)} cases."
    if over:
        title, size, _ = max(over, key=lambda r: r[2])
        eme = keyed(grouped[title])[("eme", size)]
        largest = sorted(eme["bytes"].items(), key=lambda item: -item[1])[:3]
        detail += (
            f" Over 30% on {_where(over)}; EME's largest structures there are "
            + ", ".join(f"{name} ({value / 2**20:.1f} MiB)" for name, value in largest)
            + "."
        )
    return Verdict(target, not over, detail)


def time_against(grouped, method: str, other_index: int, limit: float, target: str, baseline: str) -> Verdict:
    rows = _ratio_rows(grouped, method, other_index)
    if not rows:
        return Verdict(target, None, f"{NAMES[method]} and {baseline} were not both run on a paper dataset.")
    over = [r for r in rows if r[2] > limit]
    detail = f"{NAMES[method]}'s render time is {_span(r[2] for r in rows)} of {baseline}'s on {len(rows)} cases."
    if over:
        other = "bunyk" if other_index == 0 else "zsweep"
        detail += f" Over {limit:.0f}% on {len(over)}: {_where(over)}."
        detail += (
            _within_spread(grouped, method, other, over, limit)
            + _size_trend(rows)
            + _steps_rate(grouped, method, other)
        )
    return Verdict(target, not over, detail)


def vtk_target(grouped, results: dict) -> Verdict:
    target = (
        "EME faster than VTK's Bunyk ray-cast mapper at 512² and 1024² on every paper dataset, with less memory, "
        "and with no failed pixel where VTK's has them"
    )
    pairs = [
        (title, size, keyed(cases)[("eme", size)], keyed(cases)[("vtk-raycast", size)])
        for title, cases in grouped.items()
        for size in (512, 1024)
        if ("eme", size) in keyed(cases) and ("vtk-raycast", size) in keyed(cases)
    ]
    wrong = _wrong_where_vtk_fails(results)
    if not pairs:
        return Verdict(
            target, None, f"VTK's ray caster and EME were not run at 512² or 1024² on a paper dataset. {wrong[1]}"
        )
    slower = [
        (t, s, 100 * e["render_s"]["median"] / v["render_s"]["median"])
        for t, s, e, v in pairs
        if e["render_s"]["median"] >= v["render_s"]["median"]
    ]
    bigger = [
        (t, s, 100 * e["render_rss_mb"] / v["render_rss_mb"])
        for t, s, e, v in pairs
        if e["render_rss_mb"] >= v["render_rss_mb"]
    ]
    times = [100 * e["render_s"]["median"] / v["render_s"]["median"] for _, _, e, v in pairs]
    memory = [100 * e["render_rss_mb"] / v["render_rss_mb"] for _, _, e, v in pairs]
    detail = (
        f"On {len(pairs)} cases EME's render time is {_span(times)} of VTK's (warm renders, VTK's ray caster with "
        f"{pairs[0][3]['threads']} threads) and its peak RSS above the loaded data {_span(memory)} of VTK's. {wrong[1]}"
    )
    if slower:
        detail += f" Not faster on {_where(slower)}."
    if bigger:
        detail += f" Not smaller on {_where(bigger)}."
    return Verdict(target, not slower and not bigger and wrong[0], detail)


def _wrong_where_vtk_fails(results: dict) -> tuple[bool, str]:
    """(EME is clean wherever VTK's ray caster has wrong pixels, the sentence saying so)."""
    degenerate = {s["method"]: s for s in results["degenerate"]["summary"]}
    cases = [
        ("degenerate views", degenerate.get("eme", {}).get("wrong"), degenerate.get("vtk-raycast", {}).get("wrong"))
    ]
    for name, row in results["stress"]["table"].items():
        eme, vtk = row.get("eme", {}), row.get("vtk-raycast", {})
        cases.append((name, eme.get("wrong"), vtk.get("wrong")))
    vtk_fails = [(name, e, v) for name, e, v in cases if v and e is not None]
    eme_fails_too = [(name, e, v) for name, e, v in vtk_fails if e]
    clean = "EME has none on any of them."
    also = "EME has some too on " + ", ".join(f"{n} ({e} against VTK's {v})" for n, e, v in eme_fails_too) + "."
    sentence = f"VTK's ray caster has wrong pixels on {len(vtk_fails)} of {len(cases)} degenerate and stress sets; " + (
        also if eme_fails_too else clean
    )
    return not eme_fails_too, sentence


def verdicts(results: dict) -> list[Verdict]:
    grouped = paper_cases(results)
    me_bunyk, eme_bunyk, me_zsweep, eme_zsweep = (
        paper_span(m, i) for m, i in (("me", 0), ("eme", 0), ("me", 1), ("eme", 1))
    )
    return [
        eme_memory(grouped),
        time_against(
            grouped, "me", 0, 100, f"ME no slower than Bunyk (the paper: {me_bunyk} of Bunyk's time)", "Bunyk"
        ),
        time_against(grouped, "eme", 0, 150, f"EME at most 1.5× Bunyk's time (the paper: {eme_bunyk})", "Bunyk"),
        time_against(
            grouped, "me", 1, 100, f"ME faster than ZSweep everywhere (the paper: {me_zsweep} of its time)", "ZSweep"
        ),
        time_against(grouped, "eme", 1, 100, f"EME faster than ZSweep everywhere (the paper: {eme_zsweep})", "ZSweep"),
        vtk_target(grouped, results),
    ]
