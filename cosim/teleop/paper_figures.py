"""The headline quantities of the Lee & Li paper's Section VI, measured on a recorded run.

:func:`paper_figures` takes the recorded time series of a teleoperation run (a
``LeeLiController`` block, a master and a slave arm, a human on the master's tip
and an environment on the slave's) and returns what the paper's Figs. 5-9 and
their text report: when the contact is unstable, when each flywheel empties,
when the feedforward cancellation is switched off, the coordination error, and
the Cartesian force ratio against its static prediction. :data:`QUANTITIES`
names them, in order, with their unit and exact definition; the diagram schema's
``paper.claims`` (:mod:`cosim.teleop.paper_section`) accepts exactly these keys.

Time windows (all times in [s], run time):

* the *contact phase* runs from the first sample at which the slave's contact
  force magnitude exceeds ``contact_N`` to ``contact_end`` (the human's release);
* the *settled window* runs from ``after`` (default: 1 s after the first contact,
  past the impact transient) to ``contact_end``;
* the *final window* is the last ``final_s`` seconds of the contact phase,
  ``contact_end - final_s <= t < contact_end``.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.teleop import kinematics, tuning

#: (key, unit, definition) of every quantity :func:`paper_figures` returns, in order.
QUANTITIES = (
    ("unstable_s", "s",
     "intervals [t0, t1] of the settled window in which the contact is unstable: the "
     "peak-to-peak of the slave's contact force magnitude over a sliding window of "
     "window_s (centred, clipped to the settled window) exceeds max(threshold_min_N, "
     "threshold_fraction x its median over the contact phase); intervals closer than "
     "window_s are merged"),
    ("locked_empty_s", "s",
     "first time the locked flywheel holds less than empty_J (E_locked < 1e-3 J by "
     "default); never: None"),
    ("shape_empty_s", "s",
     "first time the shape flywheel holds less than empty_J (E_shape); never: None"),
    ("p_off_s", "s",
     "intervals [first, last sample] over the whole run in which the switching p(t) (69) "
     "is below p_off_below (0.5): the feedforward cancellation is off"),
    ("p_final_off_s", "s",
     "start of the last p_off_s interval when it lasts to the end of the contact phase: "
     "from then on the feedforward cancellation stays off (the paper's 'the shape "
     "flywheel falls below the threshold'); None if p is on when the contact ends"),
    ("qE_max_deg", "deg",
     "per link, max |qE_i| of the coordination error (7) over the settled window"),
    ("qE_final_deg", "deg",
     "per link, mean |qE_i| over the final window"),
    ("force_ratio", "-",
     "mean over the final window of |f_slave| / |f_master|: the slave's contact force "
     "magnitude over the human's force magnitude on the master (samples with "
     "|f_master| > 0)"),
    ("predicted_ratio", "-",
     "static prediction |f2| / |f1| with f2 = -J2^-T (rho J1^T f1), i.e. the f2 making "
     "rho J1^T f1 + J2^T f2 vanish, J1, J2 the master's and slave's Jacobians at the "
     "slave's pose q (both arms at q), q and f1 their means over the final window"),
    ("discharged_J", "J",
     "the most energy the teleoperator gave to the human and the environment: minus the "
     "lowest value over the run of the energy inflow into it, rho x the energy into the "
     "master's tip plus the energy into the slave's (the paper's 'Energy Inflow to the "
     "System' plots), from the audit's port integrals"),
    ("F_E_max_Nm", "N.m",
     "largest |F_E| (19) over the run, the shape part of the measured forces the "
     "controller used (its f_master, f_slave inputs through its own models): region C "
     "(76) assumes D_max >= |F_E + T_PE| (40), and the potential fields (T_PE) are off "
     "in the contact experiments; basis holds D_max and whether it bounds this"),
)

#: The keys of :data:`QUANTITIES`.
KEYS = tuple(k for k, _, _ in QUANTITIES)


# ---------------------------------------------------------------------------- roles

def teleop_roles(run: dict | None, controller: str = "controller") -> dict:
    """The blocks and force columns around a controller, found through the run's bonds.

    ``run`` is the content of ``run.json`` (``bonds`` and ``audit_spec``). The
    controller's ``master``/``slave`` ports are bonded to the arms' actuators; each
    arm's other bonded port (its tip) is bonded to the human / the environment,
    whose effort columns are the tip forces.

    Returns
    -------
    dict
        ``master``, ``slave``, ``human``, ``environment`` (block names),
        ``master_force``, ``slave_force`` (effort columns [N]), for what is found.
    """
    roles: dict = {}
    if not run:
        return roles
    partner = {}
    for a, b in (run.get("bonds") or {}).values():
        partner[a], partner[b] = b, a
    ports = {p["name"]: p for p in (run.get("audit_spec") or {}).get("ports", [])}

    def owner(port: str) -> str:
        return ports[port]["block"] if port in ports else port.split(".", 1)[0]

    def effort(port: str) -> list:
        p = ports.get(port)
        if p is None:
            return []
        return list(p["held"] if p["sign"] > 0 else p["moving"])

    for side, other in (("master", "human"), ("slave", "environment")):
        actuator = partner.get(f"{controller}.{side}")
        if actuator is None:
            continue
        robot = owner(actuator)
        roles[side] = robot
        tips = [p for p in partner if owner(p) == robot and p != actuator]
        tips.sort(key=lambda p: ports.get(p, {}).get("kind") != "LinearMechanicalPort")
        if tips:
            roles[other] = owner(partner[tips[0]])
            columns = effort(partner[tips[0]]) or effort(tips[0])
            if columns:
                roles[f"{side}_force"] = columns
    return roles


def group_rho(run: dict | None, master: str | None) -> float | None:
    """rho as the weight of a passivity group on a port of the master arm (run.json)."""
    for g in ((run or {}).get("audit_spec") or {}).get("groups", []):
        for port, weight in (g.get("weights") or {}).items():
            if master and port.split(".", 1)[0] == master and "actuator" not in port:
                return float(weight)
    return None


# ---------------------------------------------------------------------------- pieces

def static_prediction(q, f_master, rho: float, master_links, slave_links) -> float:
    """|f2| / |f1| making rho J1(q)^T f1 + J2(q)^T f2 vanish, both arms at pose q.

    Parameters
    ----------
    q : array (2,)
        The pose [rad] (the slave's joint angles).
    f_master : array (2,)
        f1, the human's force on the master's tip [N] (only its direction matters).
    rho : float
        The power scaling.
    master_links, slave_links : (l1, l2)
        Link lengths [m].
    """
    q = np.asarray(q, dtype=float)
    f1 = np.asarray(f_master, dtype=float)
    J1 = kinematics.jacobian(q, *map(float, master_links))
    J2 = kinematics.jacobian(q, *map(float, slave_links))
    f2 = -np.linalg.solve(J2.T, rho * (J1.T @ f1))
    return float(np.linalg.norm(f2) / np.linalg.norm(f1))


def intervals(t: np.ndarray, flag: np.ndarray, merge_gap: float = 0.0) -> list:
    """[[t_first, t_last], ...] of the runs of True in ``flag``; runs whose gap is at most
    ``merge_gap`` [s] are merged."""
    flag = np.asarray(flag, dtype=bool)
    if not flag.any():
        return []
    edges = np.diff(np.concatenate([[0], flag.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    out: list = []
    for a, b in zip(starts, stops):
        if out and t[a] - out[-1][1] <= merge_gap:
            out[-1][1] = float(t[b])
        else:
            out.append([float(t[a]), float(t[b])])
    return out


def sliding_peak_to_peak(x: np.ndarray, samples: int) -> np.ndarray:
    """max - min of ``x`` over a centred window of ``samples`` samples (clipped at the ends)."""
    # scipy.ndimage is imported when a contact is measured, not with the controller
    from scipy.ndimage import maximum_filter1d, minimum_filter1d
    samples = max(1, int(samples))
    # mode "nearest" repeats the end samples: the same as clipping the window for max/min.
    return (maximum_filter1d(x, samples, mode="nearest")
            - minimum_filter1d(x, samples, mode="nearest"))


def first_below(t: np.ndarray, x: np.ndarray, level: float) -> float | None:
    """The first time ``x < level``; None if never."""
    below = np.flatnonzero(np.asarray(x, dtype=float) < level)
    return float(t[below[0]]) if below.size else None


def _links(model) -> tuple | None:
    """(l1, l2) from a model (a, b, d, l1, l2) or from a mapping with l1, l2."""
    if model is None:
        return None
    if isinstance(model, dict):
        if "l1" in model and "l2" in model:
            return float(model["l1"]), float(model["l2"])
        return None
    values = np.ravel(np.asarray(model, dtype=float))
    return (float(values[3]), float(values[4])) if values.size >= 5 else None


# ---------------------------------------------------------------------------- the figures

def paper_figures(df, controller: str = "controller", *, run: dict | None = None,
                  parameters: dict | None = None, robots: dict | None = None,
                  rho: float | None = None, contact_end: float | None = None,
                  after: float | None = None, window_s: float = 0.5,
                  threshold_fraction: float = 0.10, threshold_min_N: float = 2.0,
                  contact_N: float = 1.0, empty_J: float = 1e-3, p_off_below: float = 0.5,
                  final_s: float = 0.5, inflow=None) -> dict:
    """The paper's headline quantities (:data:`QUANTITIES`) of one recorded run.

    Parameters
    ----------
    df : pandas.DataFrame
        The recorded time series: ``time`` [s], ``{controller}.qE[0..1]`` [rad],
        ``{controller}.E_locked``, ``{controller}.E_shape`` [J], ``{controller}.p``,
        the tip forces [N] and the slave's joint angles ``{slave}.q[0..1]`` [rad].
    controller : str
        The ``LeeLiController`` block.
    run : dict, optional
        The content of ``run.json``: the tip forces are the effort columns of the
        ports bonded to the arms' tips (:func:`teleop_roles`). Without it (or when
        the bonds do not say): ``human.F[i]``, ``wall.F[i]`` and ``slave.q[i]``.
    parameters : dict, optional
        The controller's parameters: ``rho``, ``master_model`` and ``slave_model``
        (a, b, d [kg m^2], l1, l2 [m]) give rho and the link lengths of the
        prediction.
    robots : dict, optional
        ``{"master": {"l1": .., "l2": ..}, "slave": {...}}``: the arms' link lengths
        [m], used where ``parameters`` has no model.
    rho : float, optional
        The power scaling; default ``parameters["rho"]``, else the weight of a
        passivity group on the master's tip (``run.json``).
    contact_end : float, optional
        The human's release [s], the end of the contact phase. Default: the first
        time after the first contact the human's ``grip`` output (if recorded) drops
        below 0.5, else the end of the run.
    after : float, optional
        Start of the settled window [s] (for ``unstable_s`` and ``qE_max_deg``);
        default 1 s after the first contact.
    window_s : float
        Length of the sliding window of ``unstable_s`` [s].
    threshold_fraction, threshold_min_N : float
        The peak-to-peak above which the contact is unstable is
        ``max(threshold_min_N, threshold_fraction * median |f_slave|)`` [N], the
        median over the contact phase.
    contact_N : float
        The contact starts when ``|f_slave|`` first exceeds it [N].
    empty_J : float
        A flywheel below it is empty [J].
    p_off_below : float
        The feedforward cancellation is off while ``p`` is below it.
    final_s : float
        Length of the final window [s].

    inflow : array, optional
        The energy inflow into the teleoperator at each sample of ``df`` [J] (rho x
        the master tip's port energy plus the slave tip's), for ``discharged_J``;
        without it that quantity is unavailable.

    Returns
    -------
    dict
        One entry per key of :data:`QUANTITIES`: interval lists ``[[t0, t1], ...]``
        [s], times [s] (None: never), per-link lists ``[link 1, link 2]`` [deg],
        ratios [-]. A quantity that cannot be computed (a missing signal, no contact)
        is None and ``basis["unavailable"][key]`` says why. ``basis`` also records
        what was used: the force columns, ``contact_start_s``, ``contact_end_s``
        (and ``contact_end_from``), ``contact_N``, ``after_s``, ``final_window_s``,
        ``threshold_N`` (and ``median_N``),
        ``rho`` (and ``rho_from``), the link lengths (and ``links_from``).
    """
    t = np.asarray(df["time"], dtype=float)
    cols = set(df.columns)
    roles = teleop_roles(run, controller)
    master, slave = roles.get("master", "master"), roles.get("slave", "slave")
    human = roles.get("human", "human")
    f1_cols = roles.get("master_force") or ["human.F[0]", "human.F[1]"]
    f2_cols = roles.get("slave_force") or ["wall.F[0]", "wall.F[1]"]
    q_cols = [f"{slave}.q[0]", f"{slave}.q[1]"]
    out: dict = {k: None for k in KEYS}
    unavailable: dict = {}
    basis: dict = {"controller": controller, "master_force": f1_cols, "slave_force": f2_cols,
                   "slave_q": q_cols, "window_s": window_s, "final_s": final_s,
                   "contact_N": contact_N,
                   "unavailable": unavailable}
    out["basis"] = basis

    def column(name: str) -> np.ndarray:
        return np.asarray(df[name], dtype=float)

    def missing(names) -> list:
        return [n for n in names if n not in cols]

    # Flywheels and p(t): over the whole run.
    for key, name in (("locked_empty_s", "E_locked"), ("shape_empty_s", "E_shape")):
        c = f"{controller}.{name}"
        if c in cols:
            out[key] = first_below(t, column(c), empty_J)
        else:
            unavailable[key] = f"{c} not recorded"
    if f"{controller}.p" in cols:
        out["p_off_s"] = intervals(t, column(f"{controller}.p") < p_off_below)
    else:
        unavailable["p_off_s"] = f"{controller}.p not recorded"
    if inflow is not None and len(inflow):
        out["discharged_J"] = max(0.0, -float(np.min(inflow)))
    else:
        unavailable["discharged_J"] = "no energy inflow (the audit's tip port energies)"

    # |F_E| over the whole run, with the rho the controller itself uses.
    _shape_force(out, df, controller, parameters,
                 rho if rho is not None else (parameters or {}).get("rho"), cols)

    # The contact phase.
    contact_keys = ("unstable_s", "qE_max_deg", "qE_final_deg", "force_ratio",
                    "predicted_ratio")
    gone = missing(f2_cols)
    if gone or len(t) < 2:
        for key in contact_keys:
            unavailable[key] = (f"slave contact force {', '.join(gone)} not recorded" if gone
                                else "fewer than two samples")
        return out
    f2 = np.linalg.norm(np.column_stack([column(c) for c in f2_cols]), axis=1)
    touching = np.flatnonzero(f2 > contact_N)
    if not touching.size:
        for key in contact_keys:
            unavailable[key] = f"no contact: |f_slave| never exceeds {contact_N:g} N"
        return out
    start = float(t[touching[0]])
    end_from = "argument"
    if contact_end is None:
        grip = f"{human}.grip"
        released = (np.flatnonzero((column(grip) < 0.5) & (t > start))
                    if grip in cols else np.zeros(0, dtype=int))
        if released.size:
            contact_end, end_from = float(t[released[0]]), f"{grip} < 0.5"
        else:
            contact_end, end_from = float(t[-1]), "end of the run"
    contact_end = float(contact_end)
    after = start + 1.0 if after is None else float(after)
    basis.update(contact_start_s=start, contact_end_s=contact_end,
                 contact_end_from=end_from, after_s=after)
    in_contact = (t >= start) & (t <= contact_end)
    settled = (t >= after) & (t <= contact_end)
    final = (t >= contact_end - final_s) & (t < contact_end) & (t >= start)
    basis["final_window_s"] = [max(start, contact_end - final_s), contact_end]

    # p_final_off_s: the p-off interval that holds at the contact's last sample
    if out.get("p_off_s") is not None:
        last = float(t[np.flatnonzero(t < contact_end)[-1]]) if (t < contact_end).any() \
            else float(t[0])
        holding = [a for a, b in out["p_off_s"] if a <= last <= b]
        out["p_final_off_s"] = holding[0] if holding else None
    else:
        unavailable["p_final_off_s"] = unavailable.get("p_off_s", "p_off_s unavailable")

    # unstable_s
    median = float(np.median(f2[in_contact])) if in_contact.any() else 0.0
    threshold = max(float(threshold_min_N), float(threshold_fraction) * median)
    basis.update(median_N=median, threshold_N=threshold)
    index = np.flatnonzero(settled)
    if index.size >= 2:
        dt = float(np.median(np.diff(t[index])))
        ptp = sliding_peak_to_peak(f2[index], round(window_s / dt) + 1 if dt > 0 else 1)
        out["unstable_s"] = intervals(t[index], ptp > threshold, merge_gap=window_s)
    else:
        unavailable["unstable_s"] = f"the settled window [{after:g}, {contact_end:g}] s is empty"

    # qE
    qE_cols = [f"{controller}.qE[0]", f"{controller}.qE[1]"]
    if missing(qE_cols):
        unavailable["qE_max_deg"] = unavailable["qE_final_deg"] = \
            f"{', '.join(missing(qE_cols))} not recorded"
    else:
        qE = np.degrees(np.abs(np.column_stack([column(c) for c in qE_cols])))
        if settled.any():
            out["qE_max_deg"] = [float(v) for v in qE[settled].max(axis=0)]
        else:
            unavailable["qE_max_deg"] = f"the settled window [{after:g}, {contact_end:g}] s " \
                                        "is empty"
        if final.any():
            out["qE_final_deg"] = [float(v) for v in qE[final].mean(axis=0)]
        else:
            unavailable["qE_final_deg"] = "the final window is empty"

    # Forces
    if missing(f1_cols):
        unavailable["force_ratio"] = unavailable["predicted_ratio"] = \
            f"master force {', '.join(missing(f1_cols))} not recorded"
        return out
    f1v = np.column_stack([column(c) for c in f1_cols])
    f1 = np.linalg.norm(f1v, axis=1)
    pushing = final & (f1 > 0.0)
    if not pushing.any():
        unavailable["force_ratio"] = unavailable["predicted_ratio"] = \
            "no force of the human on the master in the final window"
        return out
    out["force_ratio"] = float(np.mean(f2[pushing] / f1[pushing]))

    if rho is not None:
        rho_from = "argument"
    elif parameters and parameters.get("rho") is not None:
        rho, rho_from = float(parameters["rho"]), "controller parameter"
    else:
        rho, rho_from = group_rho(run, master), "group weight"
    master_links = _links((parameters or {}).get("master_model"))
    slave_links = _links((parameters or {}).get("slave_model"))
    links_from = "controller model"
    if master_links is None or slave_links is None:
        master_links = master_links or _links((robots or {}).get("master"))
        slave_links = slave_links or _links((robots or {}).get("slave"))
        links_from = "robot parameters"
    basis.update(rho=rho, rho_from=rho_from if rho is not None else None,
                 master_links=master_links, slave_links=slave_links, links_from=links_from)
    if rho is None:
        unavailable["predicted_ratio"] = "rho unknown (no controller parameter, no group weight)"
    elif master_links is None or slave_links is None:
        unavailable["predicted_ratio"] = "link lengths unknown (no model, no robot l1/l2)"
    elif missing(q_cols):
        unavailable["predicted_ratio"] = f"{', '.join(missing(q_cols))} not recorded"
    else:
        q = np.column_stack([column(c) for c in q_cols])[pushing].mean(axis=0)
        f1_mean = f1v[pushing].mean(axis=0)
        if np.linalg.norm(f1_mean) > 0 and math.isfinite(float(np.linalg.norm(f1_mean))):
            try:
                out["predicted_ratio"] = static_prediction(q, f1_mean, rho, master_links,
                                                           slave_links)
            except np.linalg.LinAlgError:
                unavailable["predicted_ratio"] = "the slave's Jacobian is singular at its pose"
        else:
            unavailable["predicted_ratio"] = "the mean human force is zero"
    return out


def _shape_force(out: dict, df, controller: str, parameters: dict | None, rho, cols) -> None:
    """F_E_max_Nm, and in ``basis`` the controller's D_max and whether it bounds it."""
    needed = [f"{controller}.{n}[{i}]" for n in ("q_master", "q_slave", "f_master",
                                                  "f_slave") for i in (0, 1)]
    models = [(parameters or {}).get(k) for k in ("master_model", "slave_model")]
    unavailable = out["basis"]["unavailable"]
    if any(n not in cols for n in needed):
        unavailable["F_E_max_Nm"] = "the controller's inputs are not recorded"
    elif rho is None or any(m is None or len(m) < 5 for m in models):
        unavailable["F_E_max_Nm"] = "rho or the controller's models unknown"
    else:
        out["F_E_max_Nm"] = float(np.max(tuning.shape_force(df, rho, *models,
                                                            controller=controller)))
        d_max = (parameters or {}).get("D_max")
        if d_max is not None:
            out["basis"].update(D_max=float(d_max),
                                D_max_bounds_F_E=bool(out["F_E_max_Nm"] <= float(d_max)))
