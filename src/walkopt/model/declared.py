"""Every optimized parameter of the model (Endo & Herr, section II.C), declared once: name, unit,
literature and default values, bounds, scale, source and hip controller. Plain data, no JAX:
the config reads the names from here; `walkopt.model.params` builds the parameter spaces on it.
"""

from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One optimized parameter: value bounds in physical units, and how it is normalized."""

    name: str
    unit: str
    literature: float  # the literature (or reasoned hand) value: where the search starts
    default: float  # the shipped walking set (see `walkopt.model.params`)
    lower: float
    upper: float
    log: bool
    source: str
    hip: str | None = None  # the hip controller (`control.hip`) it belongs to; None: both


DECLARED: tuple[Parameter, ...] = (
    # -- nine spring constants ---------------------------------------------------------------
    Parameter(
        "k_hfl_se",
        "N/m",
        1.0e6,
        2910000.0,
        1.0e5,
        1.0e7,
        True,
        "HFL tendon: secant F_max/(eps_ref l_slack) = (2000/0.5)/(0.04*0.10), GH2010",
    ),
    Parameter(
        "k_hex_se",
        "N/m",
        5.8e5,
        556000.0,
        6.0e4,
        6.0e6,
        True,
        "HEX (GLU) tendon: secant (1500/0.5)/(0.04*0.13), GH2010",
    ),
    Parameter(
        "k_achilles",
        "N/m",
        7.7e5,
        1360000.0,
        1.0e5,
        4.0e6,
        True,
        "shared Achilles tendon: secant (4000/0.5)/(0.04*0.26), GH2010 SOL",
    ),
    Parameter(
        "k_adf",
        "N*m/rad",
        150.0,
        160.0,
        5.0,
        3000.0,
        True,
        "ankle dorsiflexor clutch: loading-response plantarflexion ~0.1 rad at ~15 N*m",
    ),
    Parameter(
        "k_akp",
        "N/m",
        1.0e5,
        14000.0,
        5000.0,
        2.0e6,
        True,
        "ankle-knee posterior clutch (gastrocnemius-like): hand choice, 250 N*m/rad at the knee",
    ),
    Parameter(
        "k_kha",
        "N/m",
        2.0e4,
        32500.0,
        1000.0,
        1.0e6,
        True,
        "knee-hip anterior clutch (rectus-femoris-like): hand choice, 72 N*m/rad at the knee",
    ),
    Parameter(
        "k_khp",
        "N/m",
        3.0e4,
        17400.0,
        1000.0,
        1.0e6,
        True,
        "knee-hip posterior clutch (hamstring-like): hand choice, 75 N*m/rad at the knee",
    ),
    Parameter(
        "k_kfl",
        "N*m/rad",
        50.0,
        15.1,
        1.0,
        3000.0,
        True,
        "knee flexor clutch (resists late-swing extension): hand choice",
    ),
    Parameter(
        "k_kex",
        "N*m/rad",
        300.0,
        731.0,
        10.0,
        5000.0,
        True,
        "knee extensor clutch (stance knee): human stance quasi-stiffness ~4 N*m/rad/kg",
    ),
    # -- soleus ---------------------------------------------------------------------------
    Parameter(
        "f_max_ap",
        "N",
        8000.0,
        7180.0,
        2000.0,
        2.4e4,
        True,
        "GH2010 SOL F_max 4000 N / rho (muscle.RHO: energy-consistent lever)",
    ),
    Parameter("l_opt_ap", "m", 0.04, 0.0201, 0.02, 0.08, False, "GH2010 SOL l_opt"),
    Parameter(
        "g_ap",
        "1/N",
        1.5e-4,
        0.000337,
        1.5e-5,
        1.5e-3,
        True,
        "GH2010 soleus force feedback gain 1.2/F_max,SOL (F_max = 8000 N here)",
    ),
    Parameter(
        "theta_ref_a",
        "rad",
        0.0,
        -0.0104,
        -0.35,
        0.35,
        False,
        "swing ankle PD reference: neutral (Winter ankle at heel strike ~0 deg)",
    ),
    # -- hip: HAT PD (eq. 4) and thigh PD (eq. 5) ---------------------------------------------
    Parameter("kp_h", "1/rad", 1.91, 1.77, 0.1, 20.0, True, "GH2010 HAT PD k_p (= 1/30 deg)"),
    Parameter("kd_h", "s/rad", 0.2, 0.447, 0.01, 2.0, True, "GH2010 HAT PD k_d"),
    Parameter(
        "theta_h_ref", "rad", 0.105, 0.0131, -0.2, 0.4, False, "GH2010 HAT lean reference 6 deg"
    ),
    Parameter(
        "kp_t",
        "1/rad",
        2.0,
        0.538,
        0.1,
        20.0,
        True,
        "thigh PD k_p: hand choice near GH2010's HAT gain",
        "paper",
    ),
    Parameter(
        "kd_t",
        "s/rad",
        0.2,
        0.0336,
        0.01,
        2.0,
        True,
        "thigh PD k_d: hand choice, as GH2010's HAT",
        "paper",
    ),
    Parameter(
        "theta_t_ref",
        "rad",
        0.4,
        0.726,
        0.0,
        0.8,
        False,
        "swing thigh reference, forward of vertical: Winter hip flexion at heel strike ~20-25 deg",
        "paper",
    ),
    # -- hip: swing reflexes of the reflex controller (`control.hip: reflex`) -----------------
    Parameter(
        "k_lean",
        "1/rad",
        1.15,
        math.nan,
        0.01,
        10.0,
        True,
        "swing HFL gain on the HAT lean at toe off, GH2010 k_lean (SCONE GH2010)",
        "reflex",
    ),
    Parameter(
        "g_hfl",
        "1",
        0.35,
        math.nan,
        0.01,
        10.0,
        True,
        "swing HFL length feedback gain per l_opt, GH2010 G_HFL (SCONE GH2010; 0.5 in GH's file)",
        "reflex",
    ),
    Parameter(
        "l_off_hfl",
        "l_opt",
        0.60,
        math.nan,
        0.3,
        1.5,
        False,
        "swing HFL length feedback offset in l_opt, GH2010 l_off,HFL (SCONE; 0.65 in GH's file)",
        "reflex",
    ),
    Parameter(
        "g_hex",
        "1",
        0.4,
        math.nan,
        0.01,
        5.0,
        True,
        "swing HEX positive force feedback gain per F_max, GH2010 G_GLU (SCONE; 0.5 in GH's file)",
        "reflex",
    ),
)


def parameters(hip: str) -> tuple[Parameter, ...]:
    """Hip controller `hip`'s parameters, in their declared order."""
    return tuple(p for p in DECLARED if p.hip in (None, hip))


def names(hip: str) -> tuple[str, ...]:
    """The names of hip controller `hip`'s parameters, in their declared order."""
    return tuple(p.name for p in parameters(hip))
