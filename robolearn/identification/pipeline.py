"""Identify a data set on a model in one call: :func:`identify`, and the estimators it picks.

:data:`ESTIMATORS` maps each method name of :func:`identify` (and of ``robolearn identify
--method``) to its estimator class: the registry of :mod:`robolearn.estimation.registry`, in
which each strand declares its methods (the Spinbot strand its ``sheet``), so nothing here
names a method. :func:`identify` loads and checks the data, applies
what a simulated data set's metadata says (recorded constraint forces, friction or torque
offsets added on top of the file's), splits off a held-out part, fits, cross-validates and
compares with the model's own parameters on request; the returned
:class:`IdentificationResult` holds the fitted estimator and a JSON-ready summary.
:func:`identify_payload_data` estimates a payload on a named body from data taken with it.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robolearn import validate
from robolearn.columns import ColumnSet, passive_friction
from robolearn.dataset import TorqueDataset, load_dataset
from robolearn.errors import ArgumentTypeError, ParameterError
from robolearn.estimation.base import IdentifiabilityWarning
from robolearn.estimation.metrics import nmse
from robolearn.estimation.registry import ESTIMATORS as REGISTRY
from robolearn.identification.column_choice import check_torque_side, choose_columns
from robolearn.identification.diagnosis import (
    diagnose,
    log_noise_floor,
    metadata_noise_floor,
    residual_noise_floor,
    warnings_from,
)
from robolearn.identification.robot import RigidBodyModel, load_robot
from robolearn.identification.truth import (
    MISFIT_CAUSES,
    check_dataset,
    compare_to_truth,
    fit_warnings,
    range_warnings,
)
from robolearn.identification.validation import baseline_prediction, periodic_holdout, score, stack

__all__ = [
    "ESTIMATORS",
    "IdentificationResult",
    "identify",
    "identify_payload_data",
    "load_data",
]

#: The estimator of each method, by name (the registry; see :mod:`robolearn.estimation.registry`).
ESTIMATORS = REGISTRY


@dataclass(frozen=True)
class IdentificationResult:
    """What :func:`identify` found.

    Attributes
    ----------
    summary
        JSON-ready numbers (the ``robolearn identify --json`` object): ``parameters``,
        ``std_errors``, ``base_parameters``, ``nmse`` (and ``heldout_nmse``), the
        condition number, the verdict (``plausible``, ``violations``), ``truth`` on
        request and ``warnings``.
    estimator
        The fitted estimator.
    robot
        The model as a :class:`~robolearn.identification.robot.RigidBodyModel`.
    evaluation
        The held-out data set, or the training set when nothing was held out.
    predicted
        The estimator's joint forces on ``evaluation``, shape (N, n).
    baseline
        The model file's own parameters' joint forces on ``evaluation`` (rigid-body methods).
    """

    summary: dict
    estimator: Any
    robot: RigidBodyModel
    evaluation: TorqueDataset
    predicted: np.ndarray
    baseline: np.ndarray | None = None

    @property
    def warnings(self) -> list[str]:
        """Notes on the data and the fit (ranges left, unidentified parameters, misfit joints)."""
        return list(self.summary["warnings"])


def load_data(robot: RigidBodyModel, data, fmt: str | None = None, *, n_joints: int | None = None,
              cutoff: float | None = None, log_options: Mapping | None = None) -> TorqueDataset:
    """A data file as a data set: a robot log (``fmt="log"``, :func:`robolearn.logs.load_log`,
    columns mapped to ``robot``'s joints, ``cutoff`` its Butterworth cutoff, None: from the
    excitation's spectrum; ``log_options`` more of its keyword arguments) or one of
    :data:`robolearn.dataset.FORMATS`."""
    if fmt == "log":
        from robolearn.identification.truth import joint_units
        from robolearn.logs import load_log

        return load_log(data, robot.joint_names, cutoff=cutoff, units=joint_units(robot),
                        **dict(log_options or {}))
    if cutoff is not None:
        raise ParameterError("cutoff", "only for a robot log (format log), which is filtered")
    if log_options:
        raise ParameterError(next(iter(log_options)), "only for a robot log (format log)")
    return load_dataset(data, fmt, n_joints=n_joints)


def _apply_metadata(robot: RigidBodyModel, ds: TorqueDataset):
    """What a simulated data set's metadata says the fit must account for.

    Returns ``(data set to fit, added friction per kind, notes)``: a recorded constraint
    force channel is added back to ``u`` (``u + constraint_force`` is what the rigid-body
    model explains); friction added by the simulator on top of the file's (``viscous_added``,
    ``coulomb_added``) switches its columns on, and so does a torque offset the data's maker
    added (``offset_added``, the truth of the offset columns); constraint-contaminated data
    are noted.
    """
    meta = dict(getattr(ds, "metadata", None) or {})
    notes, added = [], {}
    for key, flag in (("viscous_added", "viscous"), ("coulomb_added", "coulomb"),
                      ("offset_added", "offsets")):
        vals = np.asarray(meta.get(key, []), dtype=float).ravel()
        if vals.size == robot.n_joints and np.all(np.isfinite(vals)) and np.any(vals != 0):
            added[flag] = vals
    fc = getattr(ds, "constraint_force", None)
    if fc is not None:
        fc = np.asarray(fc, dtype=float)
        active = int(np.any(fc != 0, axis=1).sum())
        what = [w for w, on in (
            ("an equality coupling acting in every sample", meta.get("coupling")),
            ("dry friction's departure from Fc sign(dq)", meta.get("friction_channel")),
            ("kept joint-limit, equality or contact forces", meta.get("constraint_contaminated")),
        ) if on] or ["contact, joint limit or equality"]
        notes.append(f"{active} of {ds.n_samples} samples carry a recorded constraint force "
                     f"({'; '.join(what)}); fitting u + constraint_force")
        ds = TorqueDataset(ds.q, ds.dq, ds.ddq, ds.u + fc, ds.rate, ds.joint_names, ds.units,
                           metadata=meta)
    elif meta.get("constraint_contaminated"):
        notes.append("the data set's metadata flags constraint-contaminated samples without a "
                     "constraint force channel: their torques are not explained by the model")
    return ds, added, notes


def _diagnose(est, rbd, robot, evaluation, u_hat, meta, seed, values, rate):
    """Noise floor and cause per joint (:mod:`robolearn.identification.diagnosis`)."""
    floor = metadata_noise_floor(est.predict, evaluation.q, evaluation.dq, evaluation.ddq,
                                 evaluation.u, meta, seed=seed)
    source = "metadata"
    if floor is None:  # a robot log: the noise of its unfiltered torque
        floor = log_noise_floor(meta, evaluation.u)
        source = "unfiltered torque" if floor is not None else source
    residual = evaluation.u - u_hat
    if floor is None and rate and evaluation.n_samples > 20 and meta.get("source") != "simulation":
        floor, source = residual_noise_floor(residual, evaluation.u), "residuals"
    elif floor is None:
        source = ""
    theta = np.asarray(rbd.base_parameters_, dtype=float)
    std = np.asarray(rbd.std_errors_, dtype=float)
    scale = np.maximum(np.abs(theta), 1e-12 * max(float(np.nanmax(np.abs(theta))), 1e-300))
    relative = dict(zip(rbd.base_.names, (std / scale).tolist(), strict=True))
    return diagnose(robot.joint_names, values, floor=floor, floor_source=source, metadata=meta,
                    residual=residual, dq=evaluation.dq, condition_number=rbd.condition_number_,
                    relative_std_errors=relative, columns=rbd.regressor_.columns)


def _is_real(meta: dict, fmt: str | None) -> bool:
    """Data from a robot, not from a simulation: a robot log, or metadata naming another source."""
    return fmt == "log" or meta.get("source") not in (None, "simulation")


def _split(ds: TorqueDataset, holdout: float):
    """``(train, test)``: the last ``holdout`` share held out (``test`` None when 0)."""
    if holdout <= 0:
        return ds, None
    split = round(ds.n_samples * (1 - holdout))
    if split < 2 or split >= ds.n_samples:
        raise ParameterError("holdout", f"leaves no training or held-out samples of {ds.n_samples}")
    return ds.subset(slice(0, split)), ds.subset(slice(split, None))


def identify(
    model,
    data,
    method: str = "ols",
    *,
    fmt: str | None = None,
    validate_on=None,
    columns: ColumnSet | str | None = None,
    armature: bool | None = None,
    viscous: bool | None = None,
    coulomb: bool | None = None,
    offsets: bool | None = None,
    solver: str = "CLARABEL",
    seed: int = 0,
    holdout: float = 0.0,
    truth: bool = False,
    cv: int = 0,
    cutoff: float | None = None,
    prior: str | None = None,
    log_options: Mapping | None = None,
    options: dict | None = None,
    torque_side: str | None = None,
) -> IdentificationResult:
    """Identify ``data`` on ``model`` with ``method`` (a key of :data:`ESTIMATORS`).

    Parameters
    ----------
    model
        Shipped name, ``menagerie/<robot>``, MJCF path or spec.
    data
        A data file (course ``.txt``, ``.csv`` or ``.npz``; ``fmt`` overrides the suffix;
        ``fmt="log"``: a CSV robot log, see :mod:`robolearn.logs`) or a
        :class:`~robolearn.dataset.TorqueDataset`, or a list of them: each is read (resampled
        and filtered) on its own, then they are stacked
        (:func:`~robolearn.identification.validation.stack`).
    validate_on
        Files or data sets (one or a list) of other trajectories to score the fit on, each
        read as ``data`` is: ``summary["validation"]`` has the per-joint nMSE pooled over
        them and per file, each with the model file's own parameters' nMSE on the same
        samples (the baseline row).
    method
        A registered method (:data:`ESTIMATORS`): ``"ols"``, ``"wls"``, ``"physical"``,
        ``"hybrid"``, or ``"sheet"`` (the course sheet's least squares, Spinbot only; the
        Spinbot strand declares it).
    columns
        The regressor's per-joint columns (a :class:`~robolearn.columns.ColumnSet`
        or its spec, ``"viscous,tanh(0.05),offsets"``): exactly these, in place of the four
        switches below. ``None``: the switches' columns, joined by the passive friction a
        simulated data set's metadata records (``passive_friction``).
    armature, viscous, coulomb
        Regressor columns; ``None``: exactly those the MJCF declares, plus the friction a
        simulated data set's metadata says was added. For a robot log (``fmt="log"``) with
        none of ``armature``, ``viscous``, ``coulomb``, ``offsets`` given, the columns are
        chosen by validation (:func:`~robolearn.identification.column_choice.choose_columns`:
        leave-one-file-out over several files), and ``summary["column_choice"]`` says why.
    offsets
        A constant torque offset per joint; ``None``: only when the data's metadata states
        one (``offset_added``).
    solver
        cvxpy solver of ``"physical"``.
    seed
        Seed of the random states that define the base parameters (and of the GP subsets).
    holdout
        Fraction of samples (the last ones) held out to report held-out nMSE.
    truth
        Compare with the model's own parameters (for simulated data).
    cv
        ``K >= 2``: also ``K``-fold cross-validation over contiguous folds
        (:func:`~robolearn.identification.cross_validation.cross_validate`), in
        ``summary["cv"]``; 0: none. Not together with ``holdout``.
    cutoff
        Butterworth cutoff (Hz) of a robot log (``fmt="log"``); None: from its spectrum.
    log_options
        More keyword arguments of :func:`robolearn.logs.load_log` (``joint_map``, ``gaps``,
        ``compensate_lag``, ...) for a robot log; its notes join the warnings.
    prior
        ``method="physical"`` only: ``"file"`` pulls the estimate toward the model file's
        inertial parameters with mass and centre-of-mass bounds, the weight chosen by
        validation (:class:`~robolearn.identification.prior.FilePrior`; ``summary["physical"]``
        has the total mass, the distance to the file and the per-link verdict with its rule);
        ``"none"``: no prior. None (default): ``"file"`` for a robot log, else ``"none"``.
    torque_side
        What the torque sensor measures: ``"motor"`` (rotor inertia included) or ``"link"``
        (a link-side sensor: no armature columns unless ``armature=True``). ``None``: the
        model's columns (motor side) for simulated data; motor side for real data.
    options
        Further hyper-parameters of the method's estimator (``{"n_subset": 150}`` for
        ``"hybrid"``); an unknown one is a ParameterError naming it.

    Raises
    ------
    ParameterError
        On an unknown method, a bad seed or holdout, ``truth`` with ``"sheet"``.
    ModelError, DataFormatError
        When the data do not belong to the model, or ``"sheet"`` on another robot.
    """
    if not isinstance(method, str):
        raise ParameterError("method", f"must be a method name, got {method!r}")
    declared = REGISTRY.method(method)  # an unknown name: a ParameterError listing the known
    seed = validate.seed("seed", seed)
    if isinstance(holdout, str | bytes):  # "0.3" is a robolearn error, not numpy's TypeError
        raise ArgumentTypeError("holdout", f"must be a number, got {type(holdout).__name__} {holdout!r}")
    holdout = validate.finite("holdout", holdout)
    truth = validate.flag("truth", truth)  # truth="no" is not True
    for name, value in (("armature", armature), ("viscous", viscous), ("coulomb", coulomb)):
        if value is not None:
            validate.flag(name, value)
    if not (np.isfinite(holdout) and 0 <= holdout < 1):
        raise ParameterError("holdout", f"must be a fraction in [0, 1), got {holdout}")
    if cv:
        cv = validate.integer("cv", cv, minimum=2)
        if holdout:
            raise ParameterError("cv", "K folds replace the hold-out; give one of cv and holdout")
    if offsets is not None and not isinstance(offsets, bool):
        raise ParameterError("offsets", f"must be True, False or None, got {offsets!r}")
    robot = load_robot(model)
    notes = list(robot.notes)  # e.g. the geoms of missing mesh files ignored
    declared.check_model(robot, str(model))
    if truth and not declared.rigid_body:
        rigid = ", ".join(m.name for m in REGISTRY.methods() if m.rigid_body)
        raise ParameterError("truth", f"needs a rigid-body method ({rigid})")
    # the sheet's 12-channel layout is checked by the loader (it names the file and the count);
    # any other model by check_dataset, which names the model's joints
    parts = _read_all(robot, data, fmt, declared.n_joints, cutoff, model, "data", log_options, notes)
    ds = stack([p for p, _ in parts])
    source = " + ".join(name for _, name in parts)
    checks = [] if validate_on is None else _read_all(robot, validate_on, fmt, declared.n_joints, cutoff,
                                                       model, "validate_on", log_options, notes)
    if cv and ds.n_samples < 2 * cv:  # before any fit
        raise ParameterError("cv", f"{cv} folds of {ds.n_samples} samples leave fewer than 2 samples "
                                   "per fold")
    notes += range_warnings(robot, ds.q)
    meta = {str(k): v for k, v in dict(getattr(ds, "metadata", None) or {}).items()}
    ds, added, more = _apply_metadata(robot, ds)
    passive = passive_friction(meta, robot.n_joints)
    notes += more
    if columns is None:
        if "viscous" in added and viscous is None:
            viscous = True  # friction simulated on top of the file's: its columns are needed
        if "coulomb" in added and coulomb is None:
            coulomb = True
        if "offsets" in added and offsets is None:
            offsets = True
    if not declared.rigid_body and (offsets or columns is not None):
        raise ParameterError("offsets" if offsets else "columns",
                             f"the {method} method's features have no offset column" if offsets else
                             f"the {method} method's features are fixed (no column set)")
    check_torque_side(torque_side)
    auto = (declared.rigid_body and columns is None and viscous is None and coulomb is None
            and offsets is None and armature is None and _is_real(meta, fmt))
    if torque_side == "link" and armature is None and columns is None and not auto:
        armature = False  # a link-side sensor does not see the rotor inertia
    train, test = _split(ds, holdout)
    if test is not None and ds.rate and len(parts) == 1:
        period = periodic_holdout(ds.q, train.n_samples, ds.rate)
        if period is not None:
            notes.append(
                f"the hold-out repeats training states: the excitation is periodic "
                f"({period['period_s']:.3g} s; the held-out part differs from one period earlier "
                f"by {100 * period['mismatch']:.2g}% of its spread), so its nMSE is optimistic; "
                f"validate on another trajectory (validate_on / --validate FILE), or hold out "
                f"whole periods (holdout {period['holdout_periods']:.3g})")
    choice = None
    if auto:
        # real data: the file's friction describes its simulation, not this robot
        choice = choose_columns(robot, train.X, train.u, torque_side=torque_side or "motor")
        columns = choice.columns  # reported in summary["column_choice"] (not a warning)
    if declared.rigid_body:
        cols = ColumnSet.resolve(robot.mj_model, columns, armature=armature, viscous=viscous,
                                 coulomb=coulomb, offsets=bool(offsets))
        for term in passive if columns is None else ():  # passive friction a simulation
            if cols.term(term.slot) is None:               # applied: its columns are needed
                cols = cols.with_term(term)
    est: Any = (declared.build(robot, columns=cols, seed=seed, solver=solver) if declared.rigid_body
           else declared.build(robot))
    if options:
        if not isinstance(options, dict):
            raise ParameterError("options", f"must be a dict of estimator parameters, got {options!r}")
        est.set_params(**options)  # names an unknown parameter
    if prior not in (None, "file", "none"):
        raise ParameterError("prior", f"'file' or 'none', got {prior!r}")
    if "fold_lengths" in est.get_params():  # an estimator that takes the model file as prior
        if (prior or ("file" if _is_real(meta, fmt) else "none")) == "file":
            est.set_params(prior="file", regularization="validate",
                           fold_lengths=[p.n_samples for p, _ in parts] if test is None else None)
    elif prior is not None:
        raise ParameterError("prior", "only with a method that takes a prior (physical)")
    with warnings.catch_warnings(record=True) as caught, np.errstate(all="ignore"):
        warnings.simplefilter("always", IdentifiabilityWarning)
        est.fit(train.X, train.u)
    notes += [str(w.message) for w in caught if issubclass(w.category, IdentifiabilityWarning)]
    rbd = getattr(est, "rbd_", est)
    out = {
        "model": str(model),
        "data": source,
        "method": method,
        "samples": ds.n_samples,
        "training_samples": train.n_samples,
        "parameters": rbd.parameter_dict(),
        "std_errors": rbd.std_error_dict(),
        "base_parameters": rbd.base_parameter_dict(),
        "nmse": dict(zip(robot.joint_names, np.asarray(est.nmse_).tolist(), strict=True)),
        "condition_number": rbd.condition_number_,
        "plausible": bool(rbd.plausible_),
        "violations": list(rbd.violations_),
    }
    if declared.rigid_body:
        out["regressor_columns"] = rbd.regressor_.columns.flags()
        out["columns"] = rbd.regressor_.columns.spec()
        out["unidentifiable"] = list(rbd.base_.unidentifiable)
        out["unidentified_by_data"] = list(rbd.unidentified_)
        if choice is not None:
            out["column_choice"] = choice.to_dict()
    else:  # its own report (the sheet's theta, masses and intervals)
        out[method] = est.to_dict()
    if hasattr(est, "plausibility_"):
        out["physical"] = {**est.plausibility_, "regularization": est.regularization_,
                           "validation_scores": {f"{k:g}": v for k, v in
                                                 getattr(est, "validation_scores_", {}).items()}}
    evaluation = test if test is not None else train
    u_hat = est.predict(evaluation.X)
    base_hat = None if not declared.rigid_body else baseline_prediction(rbd.regressor_, evaluation.X)
    if test is not None:
        held = nmse(test.u, u_hat)
        out["heldout_nmse"] = dict(zip(robot.joint_names, held.tolist(), strict=True))
        if base_hat is not None:
            out["heldout_baseline_nmse"] = dict(zip(robot.joint_names, nmse(test.u, base_hat).tolist(),
                                                    strict=True))
    if checks:
        val = stack([p for p, _ in checks])
        u_val = est.predict(val.X)
        base_val = None if not declared.rigid_body else baseline_prediction(rbd.regressor_, val.X)
        out["validation"] = _validation(robot, checks, val, u_val, base_val, est)
        evaluation, u_hat, base_hat = val, u_val, base_val
    if declared.rigid_body:
        findings = _diagnose(est, rbd, robot, evaluation, u_hat, meta, seed,
                             held if test is not None else np.asarray(est.nmse_), ds.rate)
        out["diagnosis"] = [f.to_dict() for f in findings]
        notes += warnings_from(findings, "held-out nMSE" if test is not None else "training nMSE")
    elif test is not None:
        notes += fit_warnings(robot.joint_names, held, what="held-out nMSE")
    else:
        known = declared.misfit_cause(train)  # e.g. the sheet on the course's own recording
        notes += fit_warnings(robot.joint_names, np.asarray(est.nmse_), what="training nMSE",
                              cause=MISFIT_CAUSES if known is None else known)
    if truth:
        pi = None
        if added or passive:  # the simulated model: the file's parameters, recorded friction / offsets
            reg = rbd.regressor_
            pi = reg.true_parameters()
            for flag, prefix in (("viscous", "Fv"), ("coulomb", "Fc"), ("offsets", "u0")):
                if flag in added and f"{prefix}_{robot.joint_names[0]}" in reg.names:
                    for j, name in enumerate(robot.joint_names):
                        pi[reg.names.index(f"{prefix}_{name}")] += added[flag][j]
            for term, sl in reg.term_slices():  # passive friction: its simulated coefficients
                if term in passive:
                    pi[sl] += passive[term]
        out["truth"] = compare_to_truth(est, None if test is None else test.X,
                                        None if test is None else test.u, true_parameters=pi)
    if cv:
        from robolearn.identification.cross_validation import cross_validate

        out["cv"] = cross_validate(est, ds.X, ds.u, cv, joint_names=robot.joint_names)
        notes += out["cv"].pop("warnings")
    if meta:
        out["data_metadata"] = meta
    out["warnings"] = notes
    return IdentificationResult(out, est, robot, evaluation, u_hat, base_hat)


def _read_all(robot, data, fmt, n_joints, cutoff, model, name: str, log_options,
              notes: list[str]) -> list[tuple[TorqueDataset, str]]:
    """Each data file (or data set) of ``data`` read and checked on its own; a log's notes
    (each naming its file where there are several) join ``notes``."""
    items = list(data) if isinstance(data, list | tuple) else [data]
    if not items:
        raise ParameterError(name, "names no data file")
    out = []
    for item in items:
        if isinstance(item, TorqueDataset):
            ds, source = item, item.source
        else:
            ds = load_data(robot, item, fmt, n_joints=n_joints, cutoff=cutoff,
                           log_options=log_options)
            source = str(item)
            log_info = dict(ds.metadata).get("log")
            found = ([str(n) for n in log_info.get("notes", [])] if isinstance(log_info, Mapping)
                     else [])  # a robot log's notes (stale rows, gaps, cutoff, lag)
            notes += [f"{source}: {n}" for n in found] if len(items) > 1 or name != "data" else found
        check_dataset(robot, ds, source=source, model=str(model))
        out.append((ds, source))
    return out


def _validation(robot, checks, val, u_val, base_val, est) -> dict:
    """The validation rows: pooled over the files and per file, the fit's and the file's nMSE."""
    names = robot.joint_names
    if base_val is None:
        return {"files": [s for _, s in checks],
                "nmse": dict(zip(names, nmse(val.u, u_val).tolist(), strict=True))}
    out = {"files": [s for _, s in checks], **score(names, val.u, u_val, base_val)}
    if len(checks) > 1:
        rows, start = [], 0
        for ds, source in checks:
            sl = slice(start, start + ds.n_samples)
            rows.append({"file": source, **score(names, val.u[sl], u_val[sl], base_val[sl])})
            start += ds.n_samples
        out["per_file"] = rows
    return out


def identify_payload_data(
    model,
    data: str | Path | TorqueDataset,
    body: str,
    *,
    arm_data: str | Path | TorqueDataset | None = None,
    method: str = "ols",
    fmt: str | None = None,
    solver: str = "CLARABEL",
    seed: int = 0,
    cutoff: float | None = None,
) -> dict:
    """The payload on ``body`` from ``data`` taken with it (``robolearn identify --payload``).

    The arm is ``model``'s own parameters or, with ``arm_data`` (data without the payload),
    fitted on those first with ``method`` (``"ols"``, ``"wls"`` or ``"physical"``); the payload
    is :func:`~robolearn.identification.payload.identify_payload` of the difference, physically
    consistent with ``method="physical"``. Returns a JSON-ready summary (``payload``: the
    :meth:`~robolearn.identification.payload.PayloadFit.to_dict`).
    """
    from robolearn.identification.payload import identify_payload

    if method not in ("ols", "wls", "physical"):
        raise ParameterError("method", f"a payload takes ols, wls or physical, got {method!r}")
    seed = validate.integer("seed", seed, minimum=0)
    robot = load_robot(model)

    def read(source):
        if isinstance(source, TorqueDataset):
            ds, name = source, source.source
        else:
            ds, name = load_data(robot, source, fmt, cutoff=cutoff), str(source)
        check_dataset(robot, ds, source=name, model=str(model))
        return ds, name

    ds, source = read(data)
    arm, arm_source = robot, None
    if arm_data is not None:
        base, arm_source = read(arm_data)
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", IdentifiabilityWarning)
            arm = REGISTRY.method(method).build(robot, seed=seed, solver=solver).fit(base.X, base.u)
    fit = identify_payload(arm, body, ds.X, ds.u, model=robot,
                           method="physical" if method == "physical" else "ols", solver=solver)
    out = {"model": str(model), "data": source, "arm_data": arm_source, "method": method,
           "samples": ds.n_samples, "payload": fit.to_dict()}
    missing = out["payload"]["unidentified"]
    out["warnings"] = ([f"the data do not excite the payload parameters {', '.join(missing)} (nan)"]
                       if missing else [])
    return out
