"""The identify report fits a 100-column terminal (robolearn.identification.text)."""

from __future__ import annotations

import numpy as np

from robolearn.identification import OLS
from robolearn.identification.text import WIDTH, format_fit, short_name
from robolearn.identification.truth import exact_dataset


def test_short_names():
    assert short_name("m_arm") == "m_arm"
    assert short_name("Iyy_link1 + 0.25 m_link2 + Ia_joint1") == "Iyy_link1+"
    assert short_name("my_l2 - 0.75 mz_l2") == "my_l2+"


def test_a_seven_dof_fit_reads_in_100_columns():
    ds = exact_dataset("menagerie/iiwa14", 400, seed=0)
    est = OLS("menagerie/iiwa14").fit(ds.X, ds.u)
    names = list(est.base_parameter_dict())
    assert max(len(n) for n in names) > WIDTH  # the long combinations this is about
    out = {"method": "ols", "model": "menagerie/iiwa14", "training_samples": ds.n_samples,
           "base_parameters": est.base_parameter_dict(), "std_errors": est.std_error_dict(),
           "nmse": dict(zip(est.regressor_.robot.joint_names, np.asarray(est.nmse_), strict=True)),
           "heldout_nmse": dict(zip(est.regressor_.robot.joint_names, np.asarray(est.nmse_), strict=True)),
           "condition_number": est.condition_number_, "plausible": est.plausible_,
           "violations": list(est.violations_)}
    text = format_fit(out)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= WIDTH
    table = lines[2:2 + len(names)]
    assert all(line.split()[0] == short_name(n) for line, n in zip(table, names, strict=True))
    # each combination is written out once, in full, below the table
    below = " ".join(" ".join(lines[2 + len(names):]).split())
    for name in names:
        if short_name(name) != name:
            assert below.count(f"{short_name(name)} = {name}") == 1
    assert sum(line.startswith("    ") and "nMSE" not in line for line in lines) > 0
