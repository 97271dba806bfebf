"""The model's vocabulary: names and orders of units, muscles, joints and events, g, defaults.

Every array that carries one entry per unit, muscle, joint or event uses the order given here, so
the physics, the trace format and the analysis agree on what index i means.
"""

GRAVITY = 9.81  # m/s^2, the one value of g: body, ground contact, cost and analysis

DEFAULT_HEIGHT = 1.87  # m, Endo & Herr's subject
DEFAULT_MASS = 81.9  # kg, Endo & Herr's subject
DEFAULT_DT = 0.0005  # s, integration time step (see docs/model.md, integration)
MIN_DT = 1e-5  # s, the smallest time step a config may set
MAX_DT = 1e-3  # s, the largest (docs/model.md, integration: the time-step sweep)
DEFAULT_KNEE_STOP_DEG = 5.0  # deg of flexion, the knee's hyperextension stop (Geyer & Herr 2010)
DEFAULT_STOP_STIFFNESS = 40.0  # N*m/deg, every joint stop's stiffness (docs/model.md, joint limits)
STANCE_PEAK_WINDOW = 40  # % of the cycle after heel strike: the stance knee flexion peak's window
SWING_FROM = 60  # % of the cycle after which the swing hip flexion peak is sought (human TO ~60 %)

UNITS = ("HFL", "HEX", "KHA", "KHP", "KEX", "KFL", "AKP", "SOL", "ADF")  # all nine per leg
MUSCLES = ("SOL", "HFL", "HEX")  # order of the per-leg muscle arrays (activation, ce_power)
CLUTCHES = ("KHA", "KHP", "KEX", "KFL", "AKP", "ADF")  # order of the per-leg clutch arrays
EVENTS = ("TO", "K48", "MAXEXT", "HS", "FF", "MAXFLEX")  # order of the per-leg event flags
JOINTS = ("hip", "knee", "ankle")  # order of the per-leg joint arrays
LEGS = ("right", "left")  # leg index 0, 1
HIP_CONTROLLERS = ("paper", "reflex")  # `control.hip`: the paper's PD laws, the swing reflexes
