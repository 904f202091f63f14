"""Print the lookup tables of aircraft/jsbsim/aircraft/autoland_uav/autoland_uav.xml.

The XML is the data; this script only documents how its tables were computed
from the cited coefficients, so they can be regenerated and checked.

    python -m aircraft.tools.aero_tables
"""
from __future__ import annotations

import numpy as np

# Beard & McLain, "Small Unmanned Aircraft", 2nd-edition Aerosonde parameters
# (mavsim_python parameters/aerosonde_parameters.py): C_L_0, C_L_alpha, stall blend M.
CL0, CL_ALPHA, M_BLEND = 0.23, 5.61, 50.0
# Stall angle of the blend.  B&M's alpha0 = 0.47 rad gives CLmax ~ 2.9 with the
# 2nd-edition lift slope, far above low-Reynolds-number wing data (3-D CLmax
# 1.2-1.4 for the SD7062/NACA 44xx class at Re ~ 2e5, Selig et al., "Summary of
# Low-Speed Airfoil Data", vol. 1, 1995); alpha0 = 0.25 rad puts CLmax at 1.25.
ALPHA0_RAD = 0.25
# Plain flap, 60 % of the span, c_f/c = 0.25: Raymer, "Aircraft Design: A
# Conceptual Approach", eq. 12.21, dCLmax = 0.9 * dCl_max * S_flapped/S_ref
# with dCl_max = 0.9 (plain flap) -> 0.49; taken as 0.5 at constant alpha.
DCL_FLAP = 0.5
# Hoerner, "Fluid-Dynamic Drag", flat plate normal to the flow: C_N ~ 2 sin(alpha).
CN_FLAT_PLATE = 2.0


def sigma(alpha: np.ndarray) -> np.ndarray:
    """B&M eq. 4.10 blending function: 0 in attached flow, 1 in separated flow."""
    a = np.exp(-M_BLEND * (alpha - ALPHA0_RAD))
    b = np.exp(M_BLEND * (alpha + ALPHA0_RAD))
    return (1 + a + b) / ((1 + a) * (1 + b))


def tables() -> dict[str, np.ndarray]:
    alpha = np.radians(np.array([-90, -30, -20, -16, -14, -12, -10, -6, -2, 0, 2, 4, 6, 8, 9, 10, 11, 12, 13,
                                 14, 15, 16, 18, 20, 25, 30, 45, 60, 90], dtype=float))
    s = sigma(alpha)
    cl_lin = CL0 + CL_ALPHA * alpha
    cl_fp = 2 * np.sign(alpha) * np.sin(alpha) ** 2 * np.cos(alpha)
    cl = (1 - s) * cl_lin + s * cl_fp
    cd_stall = s * CN_FLAT_PLATE * np.sin(np.abs(alpha)) ** 2
    flap = DCL_FLAP * (1 - s)
    return {"alpha_rad": alpha, "CL": cl, "CD_stall": cd_stall, "CL_flap_per_norm": flap}


if __name__ == "__main__":
    t = tables()
    for name in ("CL", "CD_stall", "CL_flap_per_norm"):
        print(f"<!-- {name} -->")
        for a, v in zip(t["alpha_rad"], t[name]):
            print(f"  {a:8.4f} {v:8.4f}")
    cl = t["CL"]
    print("CLmax clean", cl.max(), "at", np.degrees(t["alpha_rad"][cl.argmax()]), "deg")
