"""Decoupled vs coupled run-up: the paper's comparison of Secs. 3.1.2 and 3.2 as a table.

The paper compares the sequential approach (rigid-shell film forces driving the housing)
with the fully coupled simulation by the housing resonance peaks (rotor speed,
amplitude and the sub-synchronous frequency at each peak) and by the rotor response
(eccentricities, Sub 1/2/3 speeds). This module pairs the peaks of two resonance tables
(``HousingResonances.table()`` or the ``"housing_resonances"`` of ``summary.json``) by
their excitation order and housing mode and puts the rotor summary numbers side by side.
Plain Python over saved results: it works on two ``summary.json`` files.
"""

ROTOR_KEYS = (
    "sub1_onset_hz",
    "sub1_to_sub2_hz",
    "sub3_onset_hz",
    "sub2_freq_at_630hz",
    "sub2_freq_at_2170hz",
    "max_eccentricity_inner",
    "max_eccentricity_outer",
    "ring_speed_ratio_at_1000hz",
)


def _key(peak):
    return peak["order"], peak["mode"]


def pair_resonances(decoupled, coupled):
    """Peaks of two resonance tables matched by (order, mode), in order of rotor speed.

    Each (order, mode) pair is matched once, the peaks of each table taken by rotor
    speed (a pairing that survives small speed shifts, unlike nearest-speed matching).
    Returns dicts with ``order``, ``mode`` and the ``decoupled`` / ``coupled`` peak (or
    ``None`` where only one approach shows it).
    """
    groups = {}
    for side, table in (("decoupled", decoupled), ("coupled", coupled)):
        for peak in sorted(table, key=lambda p: p["speed_hz"]):
            groups.setdefault(_key(peak), {"decoupled": [], "coupled": []})[side].append(peak)
    rows = []
    for (order, mode), sides in groups.items():
        n = max(len(sides["decoupled"]), len(sides["coupled"]))
        for k in range(n):
            rows.append({
                "order": order,
                "mode": mode,
                "decoupled": sides["decoupled"][k] if k < len(sides["decoupled"]) else None,
                "coupled": sides["coupled"][k] if k < len(sides["coupled"]) else None,
            })
    return sorted(rows, key=lambda r: min(p["speed_hz"] for p in (r["decoupled"], r["coupled"])
                                          if p is not None))


def _ratio(a, b):
    return None if a is None or b is None or a == 0 else b / a


def compare_couplings(decoupled_summary: dict, coupled_summary: dict) -> dict:
    """The decoupled-vs-coupled comparison of two run-up summaries (``summary.json``).

    Returns ``{"resonances": [...], "rotor": {...}}``: per matched peak the rotor speed,
    time, response frequency and amplitude (units of C_o) of both approaches, the speed
    shift (coupled - decoupled) and the amplitude ratio (coupled / decoupled); per rotor
    quantity of :data:`ROTOR_KEYS` both values.
    """
    for name, summary in (("decoupled", decoupled_summary), ("coupled", coupled_summary)):
        if "housing_resonances" not in summary:
            raise ValueError(f"the {name} summary has no housing_resonances: run it with "
                             f"--coupling {name}")
    rows = []
    for pair in pair_resonances(decoupled_summary["housing_resonances"],
                                coupled_summary["housing_resonances"]):
        dec, cpl = pair["decoupled"], pair["coupled"]
        row = {"order": pair["order"], "mode": pair["mode"]}
        for side, peak in (("decoupled", dec), ("coupled", cpl)):
            for field in ("speed_hz", "time_s", "frequency_hz", "amplitude_C_o"):
                row[f"{field}_{side}"] = None if peak is None else peak[field]
        row["speed_shift_hz"] = (None if dec is None or cpl is None
                                 else cpl["speed_hz"] - dec["speed_hz"])
        row["amplitude_ratio"] = _ratio(row["amplitude_C_o_decoupled"],
                                        row["amplitude_C_o_coupled"])
        rows.append(row)
    rotor = {key: {"decoupled": decoupled_summary.get(key), "coupled": coupled_summary.get(key)}
             for key in ROTOR_KEYS}
    return {"resonances": rows, "rotor": rotor}


def _fmt(value, digits=0):
    return "-" if value is None else f"{value:.{digits}f}"


def comparison_markdown(comparison: dict) -> str:
    """The comparison as two Markdown tables (housing peaks; rotor numbers)."""
    lines = [
        "| excitation x mode | speed dec. [Hz] | speed coupl. [Hz] | shift [Hz] "
        "| freq. dec. [Hz] | freq. coupl. [Hz] | ampl. dec. [C_o] | ampl. coupl. [C_o] | ratio |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in comparison["resonances"]:
        lines.append(
            f"| {r['order']} x {r['mode']} | {_fmt(r['speed_hz_decoupled'])} "
            f"| {_fmt(r['speed_hz_coupled'])} | {_fmt(r['speed_shift_hz'])} "
            f"| {_fmt(r['frequency_hz_decoupled'])} | {_fmt(r['frequency_hz_coupled'])} "
            f"| {_fmt(r['amplitude_C_o_decoupled'], 4)} | {_fmt(r['amplitude_C_o_coupled'], 4)} "
            f"| {_fmt(r['amplitude_ratio'], 2)} |")
    lines += ["", "| rotor | decoupled (rigid shells) | coupled |", "| --- | --- | --- |"]
    for key, values in comparison["rotor"].items():
        digits = 3 if "eccentricity" in key or "ratio" in key else 0
        lines.append(f"| {key} | {_fmt(values['decoupled'], digits)} "
                     f"| {_fmt(values['coupled'], digits)} |")
    return "\n".join(lines) + "\n"
