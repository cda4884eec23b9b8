"""Owner side of the ``xray`` scheme: scalar volume → linear attenuation μ in fixed point.

The owner maps the scalars in the clear, so any map is allowed; two are built in.

* **CT (Hounsfield units)** — ``μ = μ_water·(1 + HU/1000)``, clipped at 0 (air and below),
  with μ_water = :data:`MU_WATER_60KEV` = 0.02059 mm⁻¹: water's mass attenuation
  coefficient at **60 keV**, 0.2059 cm²/g (NIST XCOM), at ρ = 1 g/cm³ — the effective
  energy of a diagnostic beam of about 120 kVp. This is the usual single-energy DRR
  conversion (bone is then ≈ 2·μ_water at +1000 HU); it ignores the energy dependence of
  bone's photo-electric part.
* **Linear** (any other volume, or a CT whose rescale is unknown) —
  ``μ = μ_top·clip((v − lo)/(hi − lo), 0, 1)``, by default lo/hi the volume's minimum and
  maximum and μ_top = μ_water: the brightest value attenuates like water.

Units: μ in mm⁻¹ when the spacing is in mm (DICOM, NIfTI in mm), so the ray sum ∫μ ds
is the dimensionless optical depth and ``exp(−∫μ ds)`` the transmission. For a volume in
other world units, μ is per that unit.

Fixed point (:class:`MuVolume`): ``μ^(d) = ⌊μ·10^d + ½⌋``, clipped to ``[0, M]`` with
``M = mu_max`` the scheme's public cap (values above it are counted in ``clipped``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..volume import Volume

#: μ of water at 60 keV in mm⁻¹ (NIST XCOM μ/ρ = 0.2059 cm²/g, ρ = 1 g/cm³)
MU_WATER_60KEV = 0.02059
#: the effective energy the HU map assumes
ENERGY_KEV = 60
MAPPINGS = ("auto", "hu", "linear")


@dataclass(frozen=True)
class MuVolume:
    """A volume of attenuation coefficients in fixed point: what the owner shares.

    mu_fixed: int64 (nz, ny, nx) μ^(d) = round(μ·10^d) in [0, mu_max].
    d: decimals; spacing/origin (x, y, z, world units); mapping: how μ was obtained (one
    line, stays with the owner); clipped: voxels whose μ^(d) was above mu_max.
    """

    mu_fixed: np.ndarray
    d: int
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mapping: str = ""
    clipped: int = 0

    @property
    def shape(self) -> tuple[int, int, int]:
        nz, ny, nx = self.mu_fixed.shape
        return (int(nz), int(ny), int(nx))

    @property
    def mu(self) -> np.ndarray:
        """μ = μ^(d)/10^d as float64 (mm⁻¹ for a volume in mm)."""
        return np.asarray(self.mu_fixed / 10.0**self.d)


def hu_to_mu(hu: np.ndarray, mu_water: float = MU_WATER_60KEV) -> np.ndarray:
    """μ = μ_water·max(0, 1 + HU/1000), float64."""
    out: np.ndarray = mu_water * np.maximum(0.0, 1.0 + np.asarray(hu, dtype=np.float64) / 1000.0)
    return out


def linear_to_mu(
    v: np.ndarray,
    lo: float | None = None,
    hi: float | None = None,
    mu_top: float = MU_WATER_60KEV,
) -> np.ndarray:
    """μ = μ_top·clip((v − lo)/(hi − lo), 0, 1), lo/hi default to v's min/max; float64."""
    a = np.asarray(v, dtype=np.float64)
    lo = float(a.min()) if lo is None else float(lo)
    hi = float(a.max()) if hi is None else float(hi)
    if not hi > lo:
        return np.zeros(a.shape)
    out: np.ndarray = mu_top * np.clip((a - lo) / (hi - lo), 0.0, 1.0)
    return out


def is_hounsfield(vol: Volume) -> bool:
    """Whether the volume says it holds CT numbers in HU (DICOM modality CT, units HU)."""
    m = vol.meta
    units = str(m.get("units", "")).upper()
    return units == "HU" or (str(m.get("modality", "")).upper() == "CT" and units in ("", "HU"))


def to_fixed(
    mu: np.ndarray, d: int, mu_max: int, *, spacing: tuple[float, float, float],
    origin: tuple[float, float, float], mapping: str,
) -> MuVolume:  # fmt: skip
    """μ^(d) = ⌊μ·10^d + ½⌋ clipped to [0, mu_max] (μ ≥ 0 float)."""
    f = np.floor(np.asarray(mu, dtype=np.float64) * 10.0**d + 0.5)
    clipped = int((f > mu_max).sum())
    fixed = np.clip(f, 0, mu_max).astype(np.int64)
    return MuVolume(fixed, d, tuple(spacing), tuple(origin), mapping, clipped)  # type: ignore[arg-type]


def attenuation(
    vol: Volume,
    *,
    d: int,
    mu_max: int,
    mapping: str = "auto",
    hu_offset: float = 0.0,
    mu_top: float = MU_WATER_60KEV,
) -> MuVolume:
    """The owner's μ^(d) volume of ``vol``.

    ``mapping``: ``"hu"`` (values + ``hu_offset`` are HU), ``"linear"`` or ``"auto"``
    (``"hu"`` when :func:`is_hounsfield`, else ``"linear"``).
    """
    if mapping not in MAPPINGS:
        raise ValueError(f"mapping must be one of {MAPPINGS}, got {mapping!r}")
    if mapping == "auto":
        mapping = "hu" if is_hounsfield(vol) else "linear"
    if mapping == "hu":
        mu = hu_to_mu(vol.data.astype(np.float64) + hu_offset)
        how = f"HU→μ at {ENERGY_KEV} keV, μ_water = {MU_WATER_60KEV} mm⁻¹, offset {hu_offset:g}"
    else:
        mu = linear_to_mu(vol.data, mu_top=mu_top)
        how = f"linear: min→0, max→{mu_top:g} per world unit"
    return to_fixed(mu, d, mu_max, spacing=vol.spacing, origin=vol.origin, mapping=how)
