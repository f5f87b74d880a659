"""The text report of an identification, readable in a 100-column terminal.

A 7-DoF arm has base parameters such as ``Iyy_link1 + 0.25 m_link2 + 1.77778 Izz_link2
+ Ia_joint1`` and longer. The table lists each base parameter under a short name - its
leading standard parameter, with ``+`` when others join it - with its value and standard
error; each combination is then written out once below the table, wrapped to the width.
Per-joint nMSE lines wrap the same way.
"""

from __future__ import annotations

import re
import textwrap
from collections.abc import Mapping

__all__ = ["WIDTH", "cv_lines", "format_fit", "format_payload", "parameter_table", "short_name"]

#: Terminal width the report is laid out for.
WIDTH = 100
_NBSP = "\u00a0"


def short_name(combination: str) -> str:
    """The leading standard parameter of a base combination, ``+`` marking that more follow."""
    lead = combination.split(" + ")[0].split(" - ")[0].strip()
    return lead if lead == combination.strip() else f"{lead}+"


def _number(value: float | None, fmt: str) -> str:
    return format(float("nan") if value is None else float(value), fmt)


def _wrapped(label: str, items: list[str], width: int, indent: int = 4) -> list[str]:
    return textwrap.wrap(", ".join(items), width=width, initial_indent=f"  {label}: ",
                         subsequent_indent=" " * indent, break_on_hyphens=False)


def parameter_table(base: Mapping[str, float], std: Mapping[str, float], width: int = WIDTH) -> list[str]:
    """The table of base parameters (short names) and the combinations below it."""
    shorts = {name: short_name(name) for name in base}
    col = max([len("base parameter")] + [len(s) for s in shorts.values()])
    lines = [f"  {'base parameter':<{col}}  {'value':>14}  {'std error':>10}"]
    for name, value in base.items():
        lines.append(f"  {shorts[name]:<{col}}  {_number(value, '14.6g')}  "
                     f"{_number(std.get(name, float('nan')), '10.3g')}")
    combos = [(shorts[n], n) for n in base if shorts[n] != n]
    if combos:
        lines.append("  where (each base parameter that combines several standard ones):")
        for short, name in combos:
            # break between terms, never inside one ("+ 0.42 m_link4" stays together)
            terms = [t.replace(" ", _NBSP) for t in re.split(r" (?=[+-] )", name)]
            lines += [ln.replace(_NBSP, " ") for ln in textwrap.wrap(
                " ".join(terms), width=width, initial_indent=f"    {short} = ",
                subsequent_indent=" " * 8, break_on_hyphens=False)]
    return lines


def cv_lines(cv: Mapping, width: int = WIDTH) -> list[str]:
    """The cross-validation part of the report: per-fold held-out nMSE, their mean and spread."""
    lines = [f"  {cv['k']}-fold cross-validation (contiguous folds), held-out nMSE per joint:"]
    for fold in cv["folds"]:
        lines += _wrapped(f"  fold {fold['fold']} (samples {fold['start']}-{fold['stop'] - 1})",
                          [f"{k} {v:.3g}" for k, v in fold["nmse"].items()], width, indent=6)
    # "+- spread" stays with its mean when the line wraps
    items = [f"{k} {cv['mean'][k]:.3g} +- {cv['std'][k]:.2g}".replace(" ", _NBSP) for k in cv["mean"]]
    lines += [ln.replace(_NBSP, " ") for ln in _wrapped("  mean +- std", items, width, indent=6)]
    return lines


def validation_lines(val: Mapping, width: int = WIDTH) -> list[str]:
    """The validation rows: the fit's and the model file's nMSE on the other trajectories."""
    lines = textwrap.wrap(f"validation on {', '.join(val['files'])}:", width=width, initial_indent="  ",
                          subsequent_indent="    ")
    lines += _wrapped("  fit nMSE", [f"{k} {v:.3g}" for k, v in val["nmse"].items()], width, indent=6)
    if "baseline_nmse" in val:
        lines += _wrapped("  model file's nMSE", [f"{k} {v:.3g}" for k, v in val["baseline_nmse"].items()],
                          width, indent=6)
        lines.append(f"    mean nMSE: fit {val['mean_nmse']:.3g}, model file {val['baseline_mean_nmse']:.3g} "
                     f"(model file / fit {val['improvement']:.3g})")
    for row in val.get("per_file", []):
        lines.append(f"    {row['file']}: fit {row['mean_nmse']:.3g}, "
                     f"model file {row['baseline_mean_nmse']:.3g}")
    return lines


def physical_lines(ph: Mapping, width: int = WIDTH) -> list[str]:
    """The physical estimate against the model file: total mass, distance, per-link verdict."""
    lines = [f"  prior: the model file, weight {ph['regularization']:g} (chosen by validation); "
             f"distance to the file {ph['distance_to_file']:.3g}",
             f"  total mass {ph['total_mass']:.4g} kg (file {ph['file_total_mass']:.4g} kg)",
             f"  {'link':<24} {'mass kg':>9} {'file kg':>9}  plausible"]
    for row in ph["links"]:
        lines.append(f"  {row['link']:<24} {row['mass']:9.4g} {row['file_mass']:9.4g}  "
                     f"{'yes' if row['plausible'] else 'no'}")
    lines += textwrap.wrap(ph["rule"], width=width, initial_indent="  rule: ", subsequent_indent=" " * 8)
    return lines


def format_fit(out: Mapping, width: int = WIDTH) -> str:
    """The text report of ``robolearn identify`` from its result dictionary."""
    lines = [f"{out['method']} identification of {out['model']} from {out['training_samples']} samples"]
    lines += parameter_table(out["base_parameters"], out.get("std_errors", {}), width)
    lines += _wrapped("nMSE", [f"{k} {v:.3g}" for k, v in out["nmse"].items()], width)
    if "heldout_nmse" in out:
        lines += _wrapped("held-out nMSE", [f"{k} {v:.3g}" for k, v in out["heldout_nmse"].items()], width)
    if "heldout_baseline_nmse" in out:
        lines += _wrapped("held-out nMSE of the model file's parameters (baseline)",
                          [f"{k} {v:.3g}" for k, v in out["heldout_baseline_nmse"].items()], width)
    if "validation" in out:
        lines += validation_lines(out["validation"], width)
    if "truth" in out:
        t = out["truth"]
        line = f"  relative base-parameter error vs the model file: {t['relative_base_error']:.3g}"
        if "heldout_relative_error" in t:
            line += f", held-out torque error {t['heldout_relative_error']:.3g}"
        lines.append(line)
    if "cv" in out:
        lines += cv_lines(out["cv"], width)
    if "physical" in out:
        lines += physical_lines(out["physical"], width)
    verdict = "yes" if out["plausible"] else "no"  # words, not a Python boolean
    lines.append(f"  condition number {out['condition_number']:.4g}, plausible: {verdict}")
    for reason in out.get("violations", []):
        lines += textwrap.wrap(reason, width=width, initial_indent="    - ", subsequent_indent=" " * 6)
    for note in out.get("accounted", []):
        lines += textwrap.wrap(note, width=width, initial_indent="  note: ", subsequent_indent=" " * 8)
    for path in out.get("figures", []):
        lines.append(f"  wrote {path}")
    return "\n".join(lines)


def format_payload(out: Mapping, width: int = WIDTH) -> str:
    """The text report of ``robolearn identify --payload`` from its result dictionary."""
    p = out["payload"]
    arm = "the model file's" if p["arm"] == "model" else f"{p['arm']} on {out['arm_data']}"
    lines = [f"payload on {p['body']} from {out['samples']} samples (arm: {arm} parameters)",
             f"  mass {p['mass']:.6g} kg, centre of mass [{', '.join(f'{c:.6g}' for c in p['com'])}] m "
             "(body frame)"]
    lines += [f"  {name:<4} {value: .6g}  +- {p['std_errors'][name]:.3g}"
              for name, value in p["parameters"].items()]
    lines += _wrapped("nMSE of the payload torques", [f"{k} {v:.3g}" for k, v in p["nmse"].items()], width)
    return "\n".join(lines)
