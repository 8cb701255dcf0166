"""The exercises of notebook 04-training: each judge computes what is right from the inputs the
notebook passes it (see ``pco.exercises``).

* 04.1 takes the trained run's two heads on the validation pairs and their targets, and
  computes the two terms of Eq. (6) from them;
* 04.2 takes the training pairs' targets as they are and builds the mean target of each
  augmented dataset from them: mirrored ``S T S`` (``pco.training.augment``), reversed the
  inverse motion ``T^-1`` (``pco.geometry``).
"""

from __future__ import annotations

import numpy as np

from pco.exercises import close as _close
from pco.exercises import dict_hint, exercise
from pco.exercises import number as _number

#: the 6-DoF components, in the order of a target (notation: p translation, q Euler angles)
COMPONENTS = ("p_x", "p_y", "p_z", "q_x", "q_y", "q_z")
#: 04.2's four datasets, as the answer names them
DATASETS = ("reverse off, mirror off", "reverse off, mirror on", "reverse on, mirror off",
            "reverse on, mirror on")


def _array(values) -> np.ndarray:
    """float64 numbers of an array, a list or a tensor (detached, on the CPU)."""
    if hasattr(values, "detach"):
        values = values.detach().cpu().numpy()
    return np.asarray(values, dtype=float)


# --- 04.1: k = 1 instead of 100 ------------------------------------------------------------


def _terms(heads, y) -> tuple[float, float]:
    """Eq. (6)'s MSE(p) and MSE(q), each the mean over a head's elements summed over the heads
    (``pco.models.pose_loss_terms``), in float64."""
    h, t = _array(heads), _array(y)
    if h.ndim == t.ndim:
        h = h[None]
    d2 = (h - t[None]) ** 2
    return (float(d2[..., :3].mean(axis=(1, 2)).sum()), float(d2[..., 3:].mean(axis=(1, 2)).sum()))


def _weight_why(answer, heads, y) -> str:
    mse_p, mse_q = _terms(heads, y)
    share = {k: k * mse_q / (mse_p + k * mse_q) for k in (1.0, 100.0)}
    return (f"On these pairs MSE(p) = {mse_p:.4g} m^2 and MSE(q) = {mse_q:.3g} rad^2: at k = 1 the "
            f"orientation is {100 * share[1.0]:.3g} % of L, at k = 100 {100 * share[100.0]:.3g} %; "
            f"k = MSE(p) / MSE(q) = {mse_p / mse_q:,.0f} would make the two terms equal.")


@exercise("04.1", "k = 1 instead of 100", why=_weight_why,
          predicted=lambda answer, heads, y: bool(_share(*_terms(heads, y), 1.0) < 0.01))
def loss_weight(answer, heads, y):
    """Right: ``{"share": k MSE(q) / (MSE(p) + k MSE(q)) at k = 1, "k_equal": MSE(p) /
    MSE(q)}`` of Eq. (6) on the run's heads (H, N, 6) against the targets (N, 6), each within
    0.1 %."""
    mse_p, mse_q = _terms(heads, y)
    hint = dict_hint(answer, ("share", "k_equal"), '{"share": float, "k_equal": float}')
    if hint:
        return hint
    share, k_equal = _number(answer["share"]), _number(answer["k_equal"])
    if share is None or k_equal is None:
        return f"both entries are numbers, got {answer['share']!r} and {answer['k_equal']!r}"
    right = _share(mse_p, mse_q, 1.0)
    if not _close(share, right):
        if _close(share, _share(mse_p, mse_q, 100.0)):
            return (f"share = {share:.4g} is the orientation's share at k = 100, the weight "
                    "training uses; the question is k = 1")
        if _close(share, 100 * right):
            return f"share = {share:.4g} is a percentage: give the fraction of L, in [0, 1]"
        if _close(share, mse_q / mse_p):
            return (f"share = {share:.4g} is k MSE(q) / MSE(p), the ratio of the two terms; the "
                    "share of L is k MSE(q) / (MSE(p) + k MSE(q))")
        return (f"share = {share:.4g} is not the orientation term's share of L at k = 1: take "
                "MSE(p) and MSE(q) over both heads (pose_loss_terms) on every validation pair")
    if not _close(k_equal, mse_p / mse_q):
        if _close(k_equal, mse_q / mse_p):
            return (f"k_equal = {k_equal:.4g} is MSE(q) / MSE(p): the k that makes k MSE(q) equal "
                    "MSE(p) is their ratio the other way up")
        return (f"k_equal = {k_equal:.4g}: solve k MSE(q) = MSE(p) for k, with both terms taken "
                "over the same pairs and heads as the share")
    return None


def _share(mse_p: float, mse_q: float, k: float) -> float:
    return k * mse_q / (mse_p + k * mse_q)


# --- 04.2: no reversed and no mirrored pairs -----------------------------------------------


def _augmented_means(targets) -> tuple[dict, int]:
    """The mean target of each of the four datasets, from the plain training targets (N, 6):
    mirrored ``S T S`` (the signs of p_y, q_x, q_z flipped), reversed ``T^-1``."""
    from pco.geometry import from_6dof, inverse, to_6dof

    y = _array(targets)
    mirrored = y * np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    backward = to_6dof(inverse(from_6dof(y)))
    sets = {DATASETS[0]: [y], DATASETS[1]: [y, mirrored], DATASETS[2]: [y, backward],
            DATASETS[3]: [y, backward, mirrored,
                          backward * np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])]}
    return {name: np.concatenate(parts).mean(axis=0) for name, parts in sets.items()}, len(y)


def _as_table(answer) -> tuple[str | None, dict]:
    """name -> 6 means (and, from a DataFrame with a 'samples' column, name -> samples)."""
    samples = {}
    if hasattr(answer, "iloc") and hasattr(answer, "index"):  # a DataFrame as the solution's
        if "samples" in getattr(answer, "columns", ()):
            samples = {str(n): answer.loc[n, "samples"] for n in answer.index}
        answer = {str(n): list(answer.loc[n].to_numpy()[-6:]) for n in answer.index}
    if not isinstance(answer, dict) or set(answer) != set(DATASETS):
        return (f"answer maps each of the four datasets {list(DATASETS)} to its mean target (a "
                f"dict, or a DataFrame indexed by those names), got {type(answer).__name__}"
                + (f" with keys {sorted(answer)}" if isinstance(answer, dict) else "")), {}
    table = {}
    for name, means in answer.items():
        row = np.asarray(means, dtype=float).ravel() if _numeric(means) else None
        if row is None or row.shape != (6,):
            return (f"answer[{name!r}] is the mean 6-DoF target [p (m), q (rad)]: 6 numbers, "
                    f"got {means!r}"), {}
        table[name] = row
    return None, {"means": table, "samples": samples}


def _numeric(values) -> bool:
    try:
        return bool(np.all(np.isfinite(np.asarray(values, dtype=float))))
    except (TypeError, ValueError):
        return False


def _zeroed(targets) -> set:
    """The components whose mean the mirror sets to exactly zero (from the targets)."""
    means, _ = _augmented_means(targets)
    plain, mirrored = means[DATASETS[0]], means[DATASETS[1]]
    return {c for c, a, b in zip(COMPONENTS, plain, mirrored) if abs(b) < 1e-12 < abs(a)}


def _augment_why(answer, targets) -> str:
    means, n = _augmented_means(targets)
    plain, back = means[DATASETS[0]], means[DATASETS[2]]
    cancels = abs(back[1]) <= 0.1 * abs(plain[1])
    return (f"The mirror pairs each target with one whose {', '.join(sorted(_zeroed(targets)))} "
            f"have the other sign, so their means are exactly 0; the reversal pairs each forward "
            f"step with its inverse, so the mean p_x drops from {plain[0]:.3g} m to "
            f"{back[0]:.2g} m, and the mean p_y goes from {plain[1]:.2g} to {back[1]:.2g} m"
            + (" (on these pairs the inverse is close to the negated vector)" if cancels else
               ": the inverse T^-1 = [-R^T p, ...] is not the negated vector")
            + f". Each augmentation doubles the {n} pairs.")


@exercise("04.2", "no reversed and no mirrored pairs", why=_augment_why,
          predicted=lambda answer, targets: _zeroed(targets))
def augmentations(answer, targets):
    """Right: the mean 6-DoF target of the training pairs plain, mirrored, reversed and both,
    each within 1e-6 + 1e-4 |mean|, from the plain targets (N, 6): a mirrored pair's target is
    ``S T S`` (p_y, q_x, q_z negated), a reversed pair's the inverse motion ``T^-1``; with a
    'samples' column, N, 2N, 2N and 4N."""
    hint, table = _as_table(answer)
    if hint:
        return hint
    truth, n = _augmented_means(targets)
    want = {DATASETS[0]: n, DATASETS[1]: 2 * n, DATASETS[2]: 2 * n, DATASETS[3]: 4 * n}
    for name, count in table["samples"].items():
        if _number(count) != want[name]:
            return (f"{name}: {count} samples; from the {n} plain pairs each augmentation "
                    f"doubles them, so {want[name]}")
    for name in DATASETS:
        got, right = table["means"][name], truth[name]
        off = np.abs(got - right) > 1e-6 + 1e-4 * np.abs(right)
        if not off.any():
            continue
        bad = ", ".join(c for c, o in zip(COMPONENTS, off) if o)
        if "reverse on" in name:
            negated = _negated_means(targets)[name]
            if np.all(np.abs(got - negated) <= 1e-6 + 1e-4 * np.abs(negated)):
                return (f"{name}: these are the means with every reversed target -v; a "
                        "reversed pair's motion is the inverse T^-1 = [-R^T p, ...], not the "
                        "negated vector (look at p_y)")
        return (f"{name}: the mean of {bad} is off; compare mean_target of the dataset that "
                "make_datasets builds with these reverse_aug / mirror_aug")
    return None


def _negated_means(targets) -> dict:
    """The means a student gets who reverses a pair by negating its 6 numbers."""
    y = _array(targets)
    sign = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    return {DATASETS[2]: np.concatenate([y, -y]).mean(axis=0),
            DATASETS[3]: np.concatenate([y, -y, y * sign, -y * sign]).mean(axis=0)}
