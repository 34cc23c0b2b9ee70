"""Material library (docs/physics.md section 8), with sources and stated assumptions.

All values SI: Young's modulus ``E`` [Pa], Poisson ratio ``nu`` [-], density
``rho`` [kg/m^3]. A scene names a material by key or gives its own values.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Material", "MATERIALS", "get_material", "friction_coefficient", "FRICTION"]


@dataclass(frozen=True, kw_only=True)
class Material:
    """An isotropic linear-elastic material."""

    name: str
    E: float  #: Young's modulus [Pa]
    nu: float  #: Poisson ratio [-]
    rho: float  #: density [kg/m^3]
    source: str
    assumed: tuple[str, ...] = ()  #: which of E, nu, rho, yield_strength are assumptions, not measurements
    #: sigma_y [Pa], 0.2 % offset: the health guard's stress bound (it stops a run beyond it; if
    #: "yield_strength" is in ``assumed``, it warns instead)
    yield_strength: float | None = None
    yield_source: str = ""

    @property
    def G(self) -> float:
        """Shear modulus ``E / (2 (1 + nu))`` [Pa]."""
        return self.E / (2.0 * (1.0 + self.nu))


#: [Pa] see the pa612_sic entry (an assumption, stated there)
YIELD_PA612 = 200e6

MATERIALS: dict[str, Material] = {
    m.name: m
    for m in (
        Material(
            name="pa612_sic", E=3.3e9, nu=0.38, rho=1250.0,
            source=("seed 000 (Hoyer & Uhlmann 2024) measured its filament values but did not publish "
                    "them; PA 6.12 filament tensile modulus ~480 kpsi (3.3 GPa), SiC-filled PA 6.12 "
                    "filament 1.25 g/cm3 (manufacturer data sheets), nu of PA 6.12 ~0.38"),
            assumed=("E", "nu", "rho", "yield_strength"),
            yield_strength=YIELD_PA612,
            yield_source=("assumed: drawn (oriented) PA 6.12 bristle is far stronger than the moulding grade "
                          "(tensile yield ~60 MPa, data sheets) and SiC filling weakens it; 200 MPa (6 % strain at "
                          "E = 3.3 GPa) is taken as the stress beyond which the filament no longer behaves as the "
                          "elastic rod of the model"),
        ),
        Material(name="steel_16mncr5", E=210e9, nu=0.30, rho=7850.0,
                 source="case-hardening steel 16MnCr5, handbook values (seed 000 workpiece)",
                 yield_strength=590e6, yield_source="EN 10084 16MnCr5, quenched and tempered core, R_p0.2 >= 590 MPa"),
        Material(name="brass_c2600", E=110e9, nu=0.331, rho=8530.0,
                 source="seed 001 (cup brush) Table 1, brass 70-30 C2600",
                 yield_strength=450e6,
                 yield_source=("C26000 cartridge brass, yield strength 0.2 % offset: ~105 MPa annealed (O61), "
                               "~435 MPa hard (H04), ~450 MPa spring (H08) (Copper Development Association data "
                               "for C26000); seed 001 does not state the temper, so the spring temper's, the "
                               "highest, is taken: beyond it the rod yields whatever its temper")),
        Material(name="steel_seed2", E=200e9, nu=0.31, rho=7930.0,
                 source="seed 001 (cup brush) Table 1, steel workpiece"),
    )
}

#: Friction coefficients by unordered material pair. Seed 001 Table 1 gives brass-steel 0.44 and
#: brass-brass 0.07; nylon (PA) on steel is 0.2-0.45 in the literature: 0.3 is an assumption, and so
#: is PA on PA (0.3).
FRICTION: dict[frozenset[str], float] = {
    frozenset({"brass_c2600", "steel_seed2"}): 0.44,
    frozenset({"brass_c2600", "steel_16mncr5"}): 0.44,
    frozenset({"brass_c2600"}): 0.07,
    frozenset({"pa612_sic", "steel_16mncr5"}): 0.3,
    frozenset({"pa612_sic", "steel_seed2"}): 0.3,
    frozenset({"pa612_sic"}): 0.3,
}


def get_material(name: str) -> Material:
    """The library material ``name``; a KeyError lists the known names."""
    try:
        return MATERIALS[name]
    except KeyError:
        raise KeyError(f"unknown material {name!r}; known: {', '.join(sorted(MATERIALS))}") from None


def friction_coefficient(a: str, b: str) -> float | None:
    """Library friction coefficient of the pair (a, b), or None if the library has none."""
    return FRICTION.get(frozenset({a, b}))
