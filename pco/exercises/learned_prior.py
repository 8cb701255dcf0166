"""The exercises of notebook 07-learned-prior: each judge computes what is right from the inputs the
notebook passes it (see ``pco.exercises``).

* 07.1 takes a drive's ``scans`` (a ``KittiOdometry``, or any list of scans with ``.poses``),
  the ``icp`` keywords of ``run_kiss_icp``, the failure thresholds ``max_t_m`` / ``max_r_deg``
  and constant velocity's failures on that drive, and runs KISS-ICP from the true motions.
* 07.2 takes the unbroken drive's true ``poses`` and the frame ``skip`` (Delta i).
* 07.3 takes the study's ``trajectories`` (drive -> {"ground truth": poses, method: poses}),
  its ``rows`` (drive, skip, method, failures) and the thresholds.
* 07.4 takes a scan's ``points`` (sensor frame), the ``local_map`` (world points), the ``poses``
  to score it at (name -> 4x4, "truth" among them) and KISS-ICP's threshold ``sigma``.
"""

from __future__ import annotations

import numpy as np

from pco.exercises import exercise
from pco.exercises.ablations import as_frame, fingerprint, numbers

_LAST: dict = {}


def _integer(answer) -> int | None:
    """A count given as an int (or a float with an integer value), else None."""
    if isinstance(answer, (bool, np.bool_)):
        return None
    if isinstance(answer, (int, np.integer)):
        return int(answer)
    if isinstance(answer, (float, np.floating)) and float(answer).is_integer():
        return int(answer)
    return None


# -------------------- 07.1 the perfect guess

def _oracle(scans, icp, max_t_m, max_r_deg) -> tuple[int, int]:
    """(failures, frames) of KISS-ICP started on every scan from the true motion; the last
    drive's kept, since one check asks for it twice (the judge and the prediction)."""
    from pco.evaluation.icp import run_kiss_icp
    from pco.geometry import relative_poses
    from pco.studies.learned_prior import failures

    poses = np.asarray(scans.poses, dtype=np.float64)
    options = {"progress": False, **dict(icp or {})}
    key = (id(scans), fingerprint(poses), repr(sorted(options.items())), max_t_m, max_r_deg)
    if _LAST.get("oracle key") != key:
        est = poses[0] @ run_kiss_icp(scans, guesses=relative_poses(poses), **options)
        _LAST.update({"oracle key": key,
                      "oracle": (failures(poses, est, max_t_m, max_r_deg), len(poses))})
    return _LAST["oracle"]


def _oracle_why(answer, scans, icp, max_t_m, max_r_deg, constant_velocity) -> str:
    n, frames = _oracle(scans, icp, max_t_m, max_r_deg)
    return (f"Started at the true motion, KISS-ICP fails on {n} of the {frames - 1} frame pairs, "
            f"against {constant_velocity} from constant velocity: "
            + ("every failure of constant velocity was a start outside ICP's basin."
               if n == 0 else
               "those left are frames where the scans themselves pull ICP away from the truth, "
               "which no initial guess can fix."))


@exercise("07.1", "the perfect guess", why=_oracle_why,
          predicted=lambda answer, scans, icp, max_t_m, max_r_deg, constant_velocity:
          _oracle(scans, icp, max_t_m, max_r_deg)[0] > 0)
def perfect_guess(answer, scans, icp, max_t_m, max_r_deg, constant_velocity):
    """The registration failures (frames whose relative pose errs more than ``max_t_m`` m or
    ``max_r_deg`` deg, ``learned_prior.failures``) of KISS-ICP given the true relative poses as
    its guesses (``run_kiss_icp(scans, guesses=relative_poses(scans.poses), **icp)``), exactly."""
    count = _integer(answer)
    if count is None:
        return (f"The answer is {answer!r}; give the number of failures, an int (the frames "
                "of KISS-ICP's run from the true motions that err more than the thresholds)")
    right, frames = _oracle(scans, icp, max_t_m, max_r_deg)
    if count == right:
        return None
    if count == constant_velocity:
        return ("That is constant velocity's count, the study's own run; run KISS-ICP with "
                "guesses=relative_poses(scans.poses), the true motions, and count its failures")
    if not 0 <= count <= frames - 1:
        return (f"A drive of {frames} scans has {frames - 1} frame pairs, so from 0 to "
                f"{frames - 1} failures")
    return ("Not the failures of KISS-ICP from the true motions: start it with "
            "guesses=relative_poses(scans.poses), put its poses at the drive's first "
            "(scans.poses[0] @ ...), and count with learned_prior.failures and the thresholds")


# -------------------- 07.2 constant velocity, scans dropped

def _cv_error(poses) -> float:
    """Mean translation (m) of the change of motion between pairs: the error of 'the last
    motion again' when the last motion was right."""
    from pco.geometry import inverse, relative_poses

    step = relative_poses(np.asarray(poses, dtype=np.float64))
    return float(np.linalg.norm((inverse(step[:-1]) @ step[1:])[:, :3, 3], axis=1).mean())


def _growth(poses, skip) -> float:
    return _cv_error(np.asarray(poses)[::skip]) / _cv_error(poses)


def _exponent(poses, skip) -> int:
    """1 where the growth is nearer Delta i, 2 nearer Delta i^2 (on a log scale), 0 neither."""
    e = np.log(_growth(poses, skip)) / np.log(skip)
    return 1 if 0.5 <= e < 1.5 else 2 if 1.5 <= e < 2.5 else 0


def _growth_why(answer, poses, skip) -> str:
    from pco.studies.learned_prior import ordinal

    g = _growth(poses, skip)
    return (f"The guess errs by the change of motion between two pairs. With every {ordinal(skip)} "
            f"scan kept each motion spans Delta i = {skip} frames, so it is Delta i times larger, "
            "and it changes over Delta i frames before the next pair: for a smoothly changing "
            f"motion the change grows like Delta i^2 = {skip * skip}. Here it grew {g:.1f}x.")


@exercise("07.2", "constant velocity with scans dropped", why=_growth_why,
          predicted=lambda answer, poses, skip: _exponent(poses, skip))
def constant_velocity_growth(answer, poses, skip):
    """The factor by which constant velocity's guess error (the mean translation of the change of
    motion between pairs, notebook 07 section 3) grows from the unbroken drive to
    ``poses[::skip]``, to a relative 1e-3."""
    try:
        got = float(answer)
    except (TypeError, ValueError):
        return f"The answer is {answer!r}; give the growth factor, one number (a float)"
    if skip < 2:
        return f"skip is {skip}: pass the largest frame skip of the sweep, Delta i >= 2"
    right = _growth(poses, skip)
    if np.isclose(got, right, rtol=1e-3):
        return None
    if np.isclose(got, 1 / right, rtol=1e-3):
        return ("This is the unbroken drive's error over the skipped one's: the factor is "
                "the inverse")
    if np.isclose(got, _cv_error(np.asarray(poses)[::skip]), rtol=1e-3):
        return ("This is the skipped drive's error in metres; divide it by the unbroken drive's "
                "to get the factor")
    from pco.geometry import relative_poses

    length = [np.linalg.norm(relative_poses(np.asarray(p))[:, :3, 3], axis=1).mean()
              for p in (np.asarray(poses)[::skip], poses)]
    if np.isclose(got, length[0] / length[1], rtol=1e-2):
        return ("This is how much the motion itself grows (about Delta i); the guess errs by the "
                "change of motion, inverse(previous motion) @ next motion, not by the motion")
    return ("Not the growth of the constant-velocity error: compute the mean translation of "
            "inverse(T_prev) @ T_next over the relative poses of poses[::skip] and of poses, "
            "and divide the first by the second")


# -------------------- 07.3 what counts as a failure

FACTORS = {"half": 0.5, "as set": 1.0, "twice": 2.0}
PLAIN, GUIDED = "kiss-icp", "kiss-icp + deeppco"
COUNTS_FORM = ("give a pandas DataFrame indexed (drive, method), one row per trajectory of the "
               "study, with the columns 'half', 'as set' and 'twice': the failures at those "
               "multiples of both thresholds")


def _recount(trajectories, max_t_m, max_r_deg, both=False, only_t=False) -> dict:
    """(drive, method) -> {"half", "as set", "twice"}: the failures at each factor (with
    ``both``, a frame failing only where both errors exceed; with ``only_t``, the rotation's
    threshold left as set: two slips a hint names)."""
    from pco.studies.learned_prior import frame_errors

    out = {}
    for drive, paths in trajectories.items():
        gt = np.asarray(paths["ground truth"])
        for method, est in paths.items():
            if method == "ground truth":
                continue
            t, r = frame_errors(gt, np.asarray(est))
            out[drive, method] = {}
            for label, f in FACTORS.items():
                over_t, over_r = t > f * max_t_m, r > (max_r_deg if only_t else f * max_r_deg)
                over = over_t & over_r if both else over_t | over_r
                out[drive, method][label] = int(np.sum(over))
    return out


def _word(plain, guided) -> str:
    """When the learned guess makes KISS-ICP start failing, as notebook 07's verdict says it."""
    if plain == guided:
        return "at the same skip"
    return "later" if guided is None or (plain is not None and guided > plain) else "earlier"


def _verdicts(trajectories, rows, max_t_m, max_r_deg) -> dict:
    """sequence -> {factor label: (plain's failing skip, guided's, the word)}."""
    from pco.studies.learned_prior import failing_skip

    counts = _recount(trajectories, max_t_m, max_r_deg)
    sequences = sorted({r["drive"].split(",")[0] for r in rows if "," in r["drive"]})
    out = {}
    for seq in sequences:
        out[seq] = {}
        for label in FACTORS:
            again = [{**r, "failures": counts[r["drive"], r["method"]][label]} for r in rows
                     if (r["drive"], r["method"]) in counts]
            plain, guided = (failing_skip(again, seq, m) for m in (PLAIN, GUIDED))
            out[seq][label] = (plain, guided, _word(plain, guided))
    return out


def _survives(answer, trajectories, rows, max_t_m, max_r_deg) -> bool:
    return all(len({w for _, _, w in v.values()}) == 1
               for v in _verdicts(trajectories, rows, max_t_m, max_r_deg).values())


def _counts_why(answer, trajectories, rows, max_t_m, max_r_deg) -> str:
    counts = _recount(trajectories, max_t_m, max_r_deg)
    (drive, method), most = max(counts.items(), key=lambda kv: kv[1]["half"] - kv[1]["twice"])
    said = "; ".join(
        f"on {seq} the learned guess makes KISS-ICP fail {v['half'][2]} at half the thresholds, "
        f"{v['as set'][2]} as set and {v['twice'][2]} at twice"
        for seq, v in _verdicts(trajectories, rows, max_t_m, max_r_deg).items())
    return (f"A frame fails when either error exceeds its threshold. The threshold matters most "
            f"for {method} on {drive} ({most['half']} failures at half, {most['as set']} as "
            f"set, {most['twice']} at twice); {said}.")


@exercise("07.3", "what counts as a failure", why=_counts_why, predicted=_survives)
def threshold_counts(answer, trajectories, rows, max_t_m, max_r_deg):
    """Every trajectory's failures (translation error > f max_t_m OR rotation error > f
    max_r_deg, per frame pair, ``learned_prior.frame_errors``) at f = 1/2, 1 and 2, exactly."""
    frame = as_frame(answer, COUNTS_FORM, columns=tuple(FACTORS))
    if isinstance(frame, str):
        return frame
    known = {(d, m) for d, paths in trajectories.items() for m in paths if m != "ground truth"}

    def key_of(index):
        ok = isinstance(index, tuple) and len(index) == 2 and tuple(map(str, index)) in known
        return tuple(map(str, index)) if ok else None

    got = numbers(frame, tuple(FACTORS), key_of, COUNTS_FORM)
    if isinstance(got, str):
        return got
    right = _recount(trajectories, max_t_m, max_r_deg)
    if set(got) != set(right):
        missing = sorted(set(right) - set(got))
        return (f"The answer has {len(got)} rows and the study {len(right)} trajectories; "
                f"missing, e.g. {missing[:3]}")
    if got == right:
        return None
    for slip, hint in (({"both": True}, "A frame fails when its translation OR its rotation "
                        "errs more than its threshold, not only when both do"),
                       ({"only_t": True}, "Both thresholds scale with the factor, the rotation's "
                        "as well as the translation's")):
        if got == {k: {c: float(n) for c, n in v.items()}
                   for k, v in _recount(trajectories, max_t_m, max_r_deg, **slip).items()}:
            return hint
    stored = {(r["drive"], r["method"]): r["failures"] for r in rows}
    wrong_as_set = [k for k in right if k in stored and got[k]["as set"] != stored[k]]
    if wrong_as_set:
        return (f"The 'as set' column should repeat the study's failures, and differs for "
                f"{wrong_as_set[0]}: count the frame pairs whose error (frame_errors(gt, est)) "
                "exceeds max_t_m or max_r_deg")
    (d, m), c = next((k, c) for k, v in right.items() for c in FACTORS if got[k][c] != v[c])
    return (f"Row ({d}, {m}), column {c!r}: not the number of frames off by more than "
            f"{FACTORS[c]:g} times the thresholds")


# -------------------- 07.4 the fit criterion by hand

FIT_COLUMNS = ("inliers", "cost", "m from the truth")


def _fit_form(poses) -> str:
    return (f"give a pandas DataFrame indexed by the names of poses {list(poses)}, with the "
            f"columns {', '.join(map(repr, FIT_COLUMNS))}")


def _fits(points, local_map, poses, sigma, *, cap=True, kernel_sigma=None, inverse=False) -> dict:
    """name -> inlier share, robust cost, metres from the truth of the scan placed at each pose
    (``cap=False``, ``kernel_sigma`` and ``inverse`` make the slips a hint names)."""
    from scipy.spatial import cKDTree

    from pco.geometry import inverse as inv

    tree, pts = cKDTree(np.asarray(local_map)[:, :3]), np.asarray(points, dtype=np.float64)[:, :3]
    s = sigma if kernel_sigma is None else kernel_sigma
    out = {}
    for name, T in poses.items():
        T = inv(np.asarray(T, dtype=np.float64)) if inverse else np.asarray(T, dtype=np.float64)
        r, _ = tree.query(pts @ T[:3, :3].T + T[:3, 3])
        kernel = r**2 / (s + r**2)
        capped = np.where(r <= 3 * sigma, kernel, 1.0) if cap else kernel
        out[name] = {"inliers": float(np.mean(r <= sigma)), "cost": float(np.mean(capped)),
                     "m from the truth": float(np.linalg.norm(
                         np.asarray(poses[name])[:3, 3] - np.asarray(poses["truth"])[:3, 3]))}
    return out


def _guesses(poses) -> list[str]:
    return [name for name in poses if name != "truth"]


def _fit_prediction(answer, points, local_map, poses, sigma):
    fits, guesses = _fits(points, local_map, poses, sigma), _guesses(poses)
    best = max(guesses, key=lambda g: fits[g]["inliers"])
    return best, best == min(guesses, key=lambda g: fits[g]["m from the truth"])


def _fit_why(answer, points, local_map, poses, sigma) -> str:
    fits, guesses = _fits(points, local_map, poses, sigma), _guesses(poses)
    best, closer = _fit_prediction(answer, points, local_map, poses, sigma)
    by_cost = min(guesses, key=lambda g: fits[g]["cost"])
    scores = (f"{best}'s guess fits better by both scores" if by_cost == best else
              f"{best}'s guess fits better by the inlier share and {by_cost}'s by the cost")
    return (f"The share of points within sigma of a map point, and the Geman-McClure cost "
            f"r^2 / (sigma + r^2) capped at 1 beyond 3 sigma, are both best at the truth "
            f"({fits['truth']['inliers']:.2f}, {fits['truth']['cost']:.3f}); {scores}, and "
            f"{best}'s is {'also' if closer else 'not'} the closer in metres.")


@exercise("07.4", "the fit criterion by hand", why=_fit_why, predicted=_fit_prediction)
def fit_by_hand(answer, points, local_map, poses, sigma):
    """For the scan's ``points`` placed at each of ``poses`` (T s), with r each point's distance
    to its nearest ``local_map`` point: the share with r <= sigma, the mean of r^2 / (sigma + r^2)
    with r > 3 sigma counted 1 (KISS-ICP's kernel, notebook 07 section 5), and the distance of
    the pose's translation from the truth's; to a relative 1e-6."""
    form = _fit_form(poses)
    frame = as_frame(answer, form, columns=FIT_COLUMNS)
    if isinstance(frame, str):
        return frame
    got = numbers(frame, FIT_COLUMNS, lambda i: str(i) if str(i) in poses else None, form)
    if isinstance(got, str):
        return got
    right = _fits(points, local_map, poses, sigma)
    if set(got) != set(right):
        return f"The rows are {sorted(got)}; score the scan at each of {sorted(right)}"

    def same(a, b, columns=FIT_COLUMNS):
        return all(np.isclose(a[n][c], b[n][c], rtol=1e-6, atol=1e-9) for n in b for c in columns)

    if same(got, right):
        return None
    for slip, hint in (({"cap": False}, "The cost counts a point farther than 3 sigma as 1 "
                        "(ICP's correspondences end there), not at the kernel's value"),
                       ({"kernel_sigma": sigma**2}, "KISS-ICP's kernel is r^2 / (sigma + r^2), "
                        "with sigma, not sigma^2"),
                       ({"inverse": True}, "The points are placed with the pose itself, T s "
                        "(sensor frame to world), not with its inverse")):
        if same(got, _fits(points, local_map, poses, sigma, **slip), ("inliers", "cost")):
            return hint
    bad = next((n, c) for n in right for c in FIT_COLUMNS
               if not np.isclose(got[n][c], right[n][c], rtol=1e-6, atol=1e-9))
    return (f"Row {bad[0]!r}, column {bad[1]!r} is off: place the points with the pose, query "
            "the nearest map point (cKDTree(local_map).query) and score the distances")
