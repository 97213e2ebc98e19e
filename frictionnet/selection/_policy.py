"""The choice of the model in a comparison, and the sentence that says why (docs/SPEC.md §7).

Each fitted model brings its inner-validation RMS friction error and its flags: it
extrapolates on the inner validation rows (inputs outside the rows it was fitted on, by the
`extrapolation_flagged` rule, beyond what every model shares), on the inputs of the held-out
block or of the ``validate`` patterns (sample share and distance only: their friction target
never takes part), or its fitted parameters are non-physical. A flagged model must beat the
best model without that flag by a clear margin — `SELECTION_MARGIN` on the inner rows it
covers, times 1/(1 − share) for a share of a scored block it extrapolates on (never, at
100 %) — otherwise the better unflagged model within reach is chosen.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Candidate", "SELECTION_MARGIN", "SELECTION_RULE", "choose"]

#: A flagged model is chosen over an unflagged one only if better by this factor (times
#: 1/(1 − share) for the share of a scored block it extrapolates on).
SELECTION_MARGIN = 1.25

#: How `choose` chooses (recorded in the results).
SELECTION_RULE = (
    "lowest RMS friction error on the inner validation rows; a model flagged as "
    "extrapolating (inner rows, or the inputs of the held-out / validate blocks) or as "
    f"non-physical is chosen only if better than the best unflagged model by "
    f"{SELECTION_MARGIN:g}× (on the inner rows it covers), times 1/(1 − share) for the "
    "share of a scored block it extrapolates on")


@dataclass
class Candidate:
    """One model as the choice sees it.

    Attributes
    ----------
    name : str
        Model name.
    score : float
        RMS friction error on the inner validation rows [N].
    inner_error : array
        Its error F − F̂ [N] on every inner validation row.
    inner_outside : array of bool
        The inner rows where its inputs are outside its fit range (shared ones excluded).
    inner_flag : str or None
        Why its inner extrapolation is flagged (None if it is not).
    scored_flags : dict
        Block name (``"held-out"``, ``"validation"``) -> (share of the block outside its
        range, beyond what every model shares; text) where flagged.
    implausible : list of str
        Non-physical fitted parameters (parametric fits).
    """

    name: str
    score: float
    inner_error: np.ndarray
    inner_outside: np.ndarray
    inner_flag: str | None = None
    scored_flags: dict[str, tuple[float, str]] = field(default_factory=dict)
    implausible: list[str] = field(default_factory=list)

    @property
    def flagged(self) -> bool:
        return bool(self.inner_flag or self.scored_flags or self.implausible)

    @property
    def margin(self) -> float:
        """The factor by which it must beat an unflagged model (1 if unflagged)."""
        m = 1.0
        if self.inner_flag or self.implausible:
            m *= SELECTION_MARGIN
        if self.scored_flags:
            share = max(s for s, _ in self.scored_flags.values())
            m *= SELECTION_MARGIN / (1.0 - share) if share < 1.0 else math.inf
        return m

    @property
    def covered_score(self) -> float:
        """RMS error [N] on the inner rows inside its range (its score if none is outside)."""
        keep = ~self.inner_outside
        if not self.inner_outside.any() or not keep.any():
            return self.score
        return float(np.sqrt(np.mean(self.inner_error[keep] ** 2)))

    @property
    def effective(self) -> float:
        """What the choice ranks by: the (covered) inner score times the margin."""
        base = self.covered_score if self.inner_flag else self.score
        return base * self.margin if math.isfinite(base) else math.inf

    def reasons(self) -> list[str]:
        out = []
        if self.inner_flag:
            out.append(self.inner_flag)
        out += [text for _, text in self.scored_flags.values()]
        out += [t if t.startswith("non-physical") else f"non-physical fit: {t}"
                for t in self.implausible]
        return out


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e ** 2))) if e.size else math.nan


def _f(v: float) -> str:
    return f"{v:.4g}" if math.isfinite(v) else "inf"


def _loses_on_covered(w: Candidate, alt: Candidate) -> tuple[bool, float, float]:
    """Inner-flagged ``w`` against ``alt`` on the inner rows ``w`` covers: (loses, w's RMS,
    alt's RMS there).
    """
    keep = ~w.inner_outside
    a, b = _rms(w.inner_error[keep]), _rms(alt.inner_error[keep])
    return not (b > w.margin * a), a, b


def choose(cands: Sequence[Candidate]) -> tuple[str | None, str, dict[str, float]]:
    """(chosen model, the sentence that says why, effective score per model).

    The model with the lowest `Candidate.effective` score (ties: the first given); an
    inner-flagged winner must also beat the best model without an inner flag on the rows it
    covers, by its margin, or it is passed over.
    """
    pool = [c for c in cands if math.isfinite(c.score)]
    eff = {c.name: c.effective for c in cands}
    if not pool:
        return None, "no model has a finite inner-validation score", eff
    best_raw = min(pool, key=lambda c: c.score)
    passed: list[str] = []
    while True:
        w = min(pool, key=lambda c: c.effective)
        if not math.isfinite(w.effective):
            w = min(pool, key=lambda c: (c.margin, c.score))
            break
        others = [c for c in pool if not c.inner_flag and c is not w]
        if w.inner_flag and others:
            alt = min(others, key=lambda c: c.effective)
            loses, a, b = _loses_on_covered(w, alt)
            if loses and len(pool) > 1:
                passed.append(f"{w.name} ({_f(a)} N on the inner rows inside its range against "
                              f"{alt.name}'s {_f(b)} N there: not better by "
                              f"{_f(w.margin)}×)")
                pool = [c for c in pool if c is not w]
                continue
        break
    return w.name, _sentence(w, best_raw, passed), eff


def _sentence(w: Candidate, best_raw: Candidate, passed: list[str]) -> str:
    if w is best_raw and not w.flagged:
        return (f"{w.name}: the lowest RMS friction error on the inner validation rows "
                f"({_f(w.score)} N), with no extrapolation or plausibility flag")
    if w is best_raw:
        return (f"{w.name}: the lowest RMS friction error on the inner validation rows "
                f"({_f(w.score)} N) although flagged — {'; '.join(w.reasons())} — every "
                f"model without its flags is more than {_f(w.margin)}× worse"
                + (" (" + "; ".join(passed) + ")" if passed else ""))
    text = (f"{w.name} ({_f(w.score)} N on the inner validation rows"
            + (", flagged: " + "; ".join(w.reasons()) if w.flagged else "") + f") over "
            f"{best_raw.name} ({_f(best_raw.score)} N), which ")
    if best_raw.flagged:
        text += ("is flagged — " + "; ".join(best_raw.reasons()) + f" — and would need to be "
                 f"better by {_f(best_raw.margin)}×")
    else:
        text += "scores better but is passed over"
    if passed:
        text += "; passed over on the data they cover: " + "; ".join(passed)
    return text
