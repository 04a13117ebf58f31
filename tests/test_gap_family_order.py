"""Order within the rigid-body family (diagnosis.diagnose.family_order, docs/notes/gap.md session 9):
the physics factors of rigid_family share the family's score; when they are undecided the member
whose own fit explains more of the gap gets the higher share, when they are decided the fit must
differ by as much as the factors do to swap them. The family's shares themselves never change."""

from __future__ import annotations

from comfort_nodes.diagnosis.diagnose import family_order, rigid_family


def _factors(k: float, c: float) -> tuple[float, float]:
    fam = rigid_family(None, k, c, bending_informative=False)  # type: ignore[arg-type]
    return fam["factor_payload"], fam["factor_suspension"]


def test_undecided_physics_lets_the_better_fit_lead() -> None:
    # dev forced draw 7/110: payload x1.45 seen as a suspension k x0.75, c x0.56 (c/k at the ±35 % edge)
    fp, fs = 0.612, 0.638  # rigid_family's split there (w_payload 0.48)
    assert family_order(fp, fs, 0.49, 0.32) == (fs, fp)  # payload alone removes 0.49, the suspension 0.32
    assert family_order(fp, fs, 0.30, 0.32) == (fp, fs)  # the suspension's fit as good: the physics' order


def test_decided_physics_needs_a_fit_as_different_as_the_factors() -> None:
    fp, fs = _factors(0.5, 1.0)  # k alone halved: no mass change (equivalent ~0), factors ~0.40 / ~0.85
    assert fs > 2 * fp
    assert family_order(fp, fs, 0.5, 0.3) == (fp, fs)  # a payload fit 1.7x better does not overturn it
    assert family_order(fp, fs, 0.5, 0.1) == (fs, fp)  # 5x better does
    assert sorted(family_order(fp, fs, 0.0, 0.0)) == sorted((fp, fs))  # the shares are kept, only swapped
