"""What a recovery guarantees against colluding datacenters: the correction policy and
the :class:`Guarantee` every :class:`~sharecast.schemes.Recovery` carries.

The counting (the same for every scheme).  r share images of one sharing with threshold k
are r values of one polynomial with k coefficients: SR-MPVR over GF(q) (degree k − 1),
SR-MSSS over the integers (degree k − 1), SR-RSS (3, k, n) with t = k − 3 random and 3
colour coefficients (also k coefficients, degree k − 1).  Any k values fix the polynomial,
so the r values form a code of length r, dimension k and minimum distance d = r − k + 1:
two different polynomials agree on at most k − 1 of the r points.  Hence, per value,

* up to r − k wrong values are always *detected* (the r − c ≥ k honest ones fix the true
  polynomial, so the r values cannot all be consistent), and
* a decoder that corrects up to t wrong values still detects s more when 2t + s ≤ r − k.

A coalition of c datacenters controls c of the r values.  A decoder with correction radius
t accepts any polynomial within distance t of what it received; the true polynomial is at
distance ≤ c, so an accepted wrong polynomial would be at distance ≤ c + t from the true
one.  It cannot exist while c + t ≤ r − k < d.  The paper's adversary controls up to
k − 1 datacenters, so the coalition-safe radius is

    t_safe = max(0, r − 2k + 1)   (so that (k − 1) + t_safe ≤ r − k),

capped at ⌊(r − k)/2⌋, the radius within which the decoded polynomial is unique whatever
the number of wrong values (the cap only matters for r > 3k − 2, where t_safe ≥ k − 1
already corrects every coalition the model allows).  With t = t_safe and c ≤ k − 1 the
result is never wrong: either c ≤ t and the values are corrected to the true ones (and
the wrong shares named), or the inconsistency is reported as detected.  Where r < 2k − 1
no radius is coalition-safe: t_safe = 0, and even agreement of all r images only rules out
coalitions of up to r − k < k − 1 datacenters — the result says so.

The coordinated forgery of issue 9 is the case c = k − 1 = 2, r = 5, k = 3: shares 2 and
4 shifted so that shares 1–4 lie on P(x) + c(x − 1)(x − 3).  With the old radius
⌊(r − k)/2⌋ = 1 the decoder "corrected" the honest share 5 (c + t = 3 > r − k = 2); with
t_safe = 0 it is detected.

Correcting more than t_safe is an explicit assumption (``correct=t``: at most t
datacenters are faulty); the result is then labelled ``corrected`` under that assumption,
never ``verified``, and says which coalitions it no longer covers (c > r − k − t).

Real-valued shares (SR-MSSS, SR-RSS) use the same counting with "agree" meaning "within
the residual tolerance" (:mod:`sharecast.sharing._residual`): a change smaller than the
stated share precision is not a detectable disagreement, so a verified or corrected image
of these schemes is the honest one only up to a bound B per value, and its text counts the
colour values within B of a level boundary (``caveat``; :func:`._common.tolerance_caveat`).
For every scheme a share value outside the range its parameters allow (or not finite) is a
wrong share wherever it appears (issue 22), and every comparison reads NaN or ±inf as
"disagree".  Opacity is a repetition code over
the share images that carry it (distance r); correcting minorities of at most t of them is
safe for the same t, since t ≤ r − 2k + 1 < r − c.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

__all__ = ["Guarantee", "Level", "max_correction", "resolve_correction", "safe_correction"]


class Level(StrEnum):
    """How far a recovered image can be trusted."""

    VERIFIED = "verified"  # all r > k share images agree
    CORRECTED = "corrected"  # some values corrected within the radius t, none left over
    DETECTED = "detected"  # inconsistency beyond the radius: tampering, image not trusted
    UNCHECKED = "unchecked"  # only k share images (or verification off): nothing checked
    FAILED = "failed"  # no image (too few or incompatible share images)


def max_correction(r: int, k: int) -> int:
    """⌊(r − k)/2⌋: the largest radius with a unique decoding (0 when r ≤ k)."""
    return max(0, (r - k) // 2)


def safe_correction(r: int, k: int) -> int:
    """The coalition-safe default radius min(max(0, r − 2k + 1), ⌊(r − k)/2⌋).

    With it, k − 1 colluding datacenters plus t corrections never reach another codeword
    ((k − 1) + t ≤ r − k, module docstring): a coalition of up to k − 1 is corrected
    (c ≤ t) or detected, never accepted as a wrong image.
    """
    return min(max(0, r - 2 * k + 1), max_correction(r, k))


def resolve_correction(r: int, k: int, correct: int | None) -> tuple[int, bool]:
    """``(t, assumed)``: the radius to decode with and whether it exceeds the safe default.

    ``correct=None`` is the coalition-safe default; an explicit t is capped at
    ⌊(r − k)/2⌋ (no unique decoding beyond) and marked as an assumption when above
    :func:`safe_correction`.
    """
    safe = safe_correction(r, k)
    if correct is None:
        return safe, False
    if isinstance(correct, bool) or not isinstance(correct, int) or correct < 0:
        raise ValueError(f"correct must be an integer >= 0, got {correct!r}")
    t = min(int(correct), max_correction(r, k))
    return t, t > safe


def _n(count: int, word: str) -> str:
    return f"{count} {word}" + ("" if count == 1 else "s")


@dataclass(frozen=True)
class Guarantee:
    """What one recovery guarantees, in numbers and in words.

    level: :class:`Level`.  r: share images checked (k in fast mode, 0 when failed).
    k: threshold.  t: correction radius used (wrong values per pixel corrected around; 0:
    detection only).  detects: any coalition of at most this many datacenters cannot make
    this recovery return a wrong image labelled verified or corrected (r − k − t; 0 when
    nothing was checked).  assumed: t is above the coalition-safe default (an explicit
    assumption that at most t datacenters are faulty).  corrected_shares: shares found
    wrong and corrected around.  text: the guarantee in one sentence.
    """

    level: Level
    r: int
    k: int
    t: int
    detects: int
    text: str
    assumed: bool = False
    corrected_shares: tuple[int, ...] = ()

    def __str__(self) -> str:
        return self.text

    @property
    def coalition_safe(self) -> bool:
        """Whether any k − 1 colluding datacenters (the paper's adversary) are covered."""
        return self.level in (Level.VERIFIED, Level.CORRECTED) and self.detects >= self.k - 1

    @property
    def trusted(self) -> bool:
        """The image passed its checks (verified, or corrected within the radius)."""
        return self.level in (Level.VERIFIED, Level.CORRECTED)

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON form (viewers, reports)."""
        return {
            "level": self.level.value,
            "r": self.r,
            "k": self.k,
            "t": self.t,
            "detects": self.detects,
            "assumed": self.assumed,
            "corrected_shares": list(self.corrected_shares),
            "text": self.text,
        }

    # -- constructors -------------------------------------------------------------------

    @classmethod
    def failed(cls, reason: str, k: int = 0) -> Guarantee:
        """No image: ``reason`` says why (too few or incompatible share images)."""
        return cls(Level.FAILED, 0, k, 0, 0, f"failed: {reason}")

    @classmethod
    def unchecked(cls, r: int, k: int, *, verify: bool = True) -> Guarantee:
        """Nothing could be cross-checked."""
        why = (
            f"only k = {k} share images: nothing could be checked" if verify else "verification off"
        )
        return cls(Level.UNCHECKED, r, k, 0, 0, f"NOT verified ({why})")

    @classmethod
    def checked(
        cls,
        r: int,
        k: int,
        t: int,
        *,
        assumed: bool,
        named: tuple[int, ...],
        corrected_values: int,
        unresolved: int,
        remarks: tuple[str, ...] = (),
        caveat: str = "",
    ) -> Guarantee:
        """The guarantee of a checked recovery (r > k) decoded with radius ``t``.

        ``caveat``: how far an accepted (verified or corrected) image may still be from the
        honest one (SR-MSSS: colours within the share tolerance of a level boundary),
        appended to the text; empty when the accepted image is exact."""
        detects = max(0, r - k - t)
        coal = _coalition(r, k, t, detects, assumed)
        if unresolved:
            who = f"; share(s) {list(named)} found wrong" if named else ""
            why = "; ".join(remarks)
            text = (
                f"TAMPERING DETECTED: {_n(unresolved, 'value')} inconsistent across the {r} "
                f"share images and not correctable with radius {t}"
                + (f" ({why})" if why else "")
                + f"{who}; the image must not be trusted"
            )
            return cls(Level.DETECTED, r, k, t, detects, text, assumed, named)
        if named:
            text = (
                f"corrected {_n(len(named), 'share')} {list(named)} at "
                f"{_n(corrected_values, 'value')} under the assumption that at most "
                f"{_n(t, 'datacenter')} {'is' if t == 1 else 'are'} faulty; {coal}"
                + (f"; {caveat}" if caveat else "")
            )
            return cls(Level.CORRECTED, r, k, t, detects, text, assumed, named)
        text = f"verified: all {r} share images agree; {coal}" + (f"; {caveat}" if caveat else "")
        return cls(Level.VERIFIED, r, k, t, detects, text, assumed, ())

    @classmethod
    def legacy(
        cls,
        used: tuple[int, ...],
        *,
        verified: bool,
        corrected: bool,
        tampered: bool,
        unresolved: int,
        named: tuple[int, ...],
    ) -> Guarantee:
        """A guarantee from the old boolean fields (a :class:`Recovery` built without one,
        e.g. by a plug-in scheme): no coalition bound is claimed."""
        r = len(used)
        if tampered and not corrected:
            return cls(
                Level.DETECTED, r, 0, 0, 0, f"TAMPERING DETECTED: {unresolved} value(s)", False
            )
        if corrected:
            return cls(Level.CORRECTED, r, 0, 0, 0, f"corrected shares {list(named)}", True, named)
        if verified:
            return cls(Level.VERIFIED, r, 0, 0, 0, f"verified by the scheme ({r} share images)")
        return cls(Level.UNCHECKED, r, 0, 0, 0, "NOT verified (the scheme checked nothing)")


def _coalition(r: int, k: int, t: int, detects: int, assumed: bool) -> str:
    """The coalition clause: what colluding datacenters could and could not do."""
    adv = k - 1
    if detects >= adv:
        s = f"any {_n(detects, 'colluding datacenter')} would have been detected"
        if t:
            s += f", or corrected if at most {t}"
        return s
    parts = []
    if detects:
        parts.append(f"any {_n(detects, 'colluding datacenter')} would have been detected")
    if assumed:
        parts.append(
            f"correcting {t} is beyond the coalition-safe radius {safe_correction(r, k)}: a "
            f"coalition of {adv} (k − 1) could have made a wrong image look "
            f"{'corrected' if t else 'verified'}"
        )
    else:
        parts.append(
            f"a coalition of {adv} (k − 1) datacenters could go undetected "
            f"(r − k = {r - k} < k − 1: ask more datacenters)"
        )
    return "; ".join(parts)
