# Type stubs of the Python module bumpless (apps/python), for editors and type checkers.
# SI units everywhere; the unit of each field is in its comment (and in its docstring at run time).
import enum
import os
from typing import Iterator, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

class FieldError(ValueError):
    """Invalid input naming the field; str(e) is the CLI's text."""
    field: str     # the field's path, e.g. "plant.M" (a file's key for a value read from a file)
    expected: str  # what the field must be: "must be a finite number > 0 kg"
    got: str       # the value found, as text ("" when none is named)
    file: str      # the file that set it ("" when not from a file)
    line: int      # 1-based line in that file (0: none)

class ValveModel(enum.Enum):
    static = 0
    first_order = 1
    second_order = 2

class PlantParams:
    M: float                # moving mass [kg]
    b: float                # viscous friction coefficient [N s/m]
    k: float                # load stiffness [N/m]
    g: float                # gravity along the rod axis, extension upwards [m/s^2]
    F_offset: float         # constant load force opposing extension [N]
    F_C: float              # Coulomb friction level [N]
    F_S: float              # static (breakaway) friction level [N]
    v_s: float              # Stribeck velocity [m/s]
    v_t: float              # tanh smoothing velocity [m/s]
    S: float                # piston annulus area [m^2]
    stroke: float           # total stroke, |y| <= stroke / 2 [m]
    V0: float               # chamber volume at mid-stroke [m^3]
    beta: float             # effective bulk modulus [Pa]
    pP: float               # supply pressure [Pa]
    pT: float               # tank pressure [Pa]
    ra: float               # lumped valve flow gain [m^3 s^-1 V^-1 Pa^-1/2]
    u_max: float            # valve input limit [V]
    p_reg: float            # signed-square-root regularisation half-width [Pa]
    valve: ValveModel       # spool dynamics
    valve_bandwidth: float  # spool corner / natural frequency [Hz]
    valve_damping: float    # second-order spool damping ratio [1]
    def __init__(self, **kwargs: float) -> None: ...
    def validate(self) -> None: ...

def default_plant() -> PlantParams: ...

class PositionGains:
    c1: float          # [1/s]
    c2: float          # [1/s]
    c3: float          # [1/s]
    valve_lead: float  # [1]
    def __init__(self, *, c1: float = ..., c2: float = ..., c3: float = ...,
                 valve_lead: float = ...) -> None: ...

class ForceGains:
    K_f: float               # [1/s]
    valve_lead: float        # [1]
    sampled_force_law: bool  # the exact-ZOH force law (static valve)
    def __init__(self, *, K_f: float = ..., valve_lead: float = ...,
                 sampled_force_law: bool = ...) -> None: ...

class ControllerOptions:
    Ts: float                   # control period [s]
    velocity_prediction: bool
    position: PositionGains
    force: ForceGains
    def __init__(self, *, Ts: float = ..., velocity_prediction: bool = ...,
                 position: PositionGains = ..., force: ForceGains = ...) -> None: ...

def paper_controller_options() -> ControllerOptions: ...

class HoldSegment:
    duration: float  # [s]
    def __init__(self, *, duration: float = ...) -> None: ...

class MoveSegment:
    target: float    # [m]
    duration: float  # [s]
    def __init__(self, *, target: float = ..., duration: float = ...) -> None: ...

class ForceSineSegment:
    amplitude: float     # [N]
    frequency: float     # [Hz]
    periods: float       # [1]
    ramp_periods: float  # [1]
    def __init__(self, *, amplitude: float = ..., frequency: float = ..., periods: float = ...,
                 ramp_periods: float = ...) -> None: ...

Segment = Union[HoldSegment, MoveSegment, ForceSineSegment]

class Program:
    y_start: float  # [m]
    segments: list[Segment]  # a copy: assign a new list to change it
    @property
    def duration(self) -> float: ...  # [s]
    def __init__(self, *, y_start: float = ..., segments: Sequence[Segment] = ...) -> None: ...

def default_program() -> Program: ...

class SwitchPolicy(enum.Enum):
    naive = 0
    hysteresis = 1
    fixed = 2
    analytic = 3
    supplied = 4
    reinitialised = 5

class ResidualModel(enum.Enum):
    sampled = 0
    paper = 1

class HysteresisSignal(enum.Enum):
    position = 0
    force = 1

class ForceEntry(enum.Enum):
    scheduled = 0
    force_threshold = 1

class HysteresisOptions:
    signal: HysteresisSignal
    release: float  # [m] or [N]
    arm: float      # [m] or [N]
    def __init__(self, **kwargs: object) -> None: ...

class SwitchingOptions:
    policy: SwitchPolicy
    residual_model: ResidualModel
    F_tol: float            # [N]
    eps_F: float            # [N]
    fixed_width: float      # [s]
    supplied_widths: list[float]  # [s]
    max_dead_zone: float    # [s]
    hysteresis: HysteresisOptions
    entry: ForceEntry
    entry_threshold: float  # [N]
    metrics_window: float   # [s]
    reinitialise: bool
    path_time_factor: float  # [1]
    max_path_jerk: float    # [m/s^3]
    rest_velocity: float    # [m/s]
    force_start_periods: float  # [1]
    def __init__(self, **kwargs: object) -> None: ...

class SensorNoise:
    sigma_y: float  # [m]
    sigma_p: float  # [Pa]
    sigma_v: float  # [m/s]
    feed_back: bool
    seed: int
    def __init__(self, **kwargs: object) -> None: ...

class SimulationOptions:
    plant_step: float  # [s]
    decimation: int
    t_end: float       # [s]
    x0: Optional[npt.NDArray[np.float64]]  # (y [m], v [m/s], p1 [Pa], p2 [Pa])
    noise: SensorNoise
    control_delay: int  # [1] 0 or 1 control periods
    def __init__(self, **kwargs: object) -> None: ...

class Scenario:
    plant: PlantParams
    model: Optional[PlantParams]
    controller: ControllerOptions
    program: Program
    switching: SwitchingOptions
    simulation: SimulationOptions
    def __init__(self, *, plant: PlantParams = ..., model: Optional[PlantParams] = ...,
                 controller: ControllerOptions = ..., program: Program = ...,
                 switching: SwitchingOptions = ..., simulation: SimulationOptions = ...) -> None: ...
    def to_toml(self, comment: str = "") -> str: ...
    def save(self, path: Union[str, os.PathLike[str]], comment: str = "") -> None: ...
    def validate(self) -> None: ...

def default_scenario() -> Scenario: ...
def load_scenario(path: Union[str, os.PathLike[str]]) -> Scenario: ...
def scenario_from_toml(text: str, file_name: str = "<string>") -> Scenario: ...

class TimeSeries:
    def __getitem__(self, name: str) -> npt.NDArray[np.float64]: ...  # read-only view, no copy
    def __contains__(self, name: str) -> bool: ...
    def __len__(self) -> int: ...
    def __iter__(self) -> Iterator[str]: ...
    def keys(self) -> list[str]: ...
    @property
    def columns(self) -> list[str]: ...
    @property
    def units(self) -> dict[str, str]: ...
    @property
    def headers(self) -> list[str]: ...
    @property
    def rows(self) -> int: ...
    def to_dict(self) -> dict[str, npt.NDArray[np.float64]]: ...
    def to_array(self) -> npt.NDArray[np.float64]: ...  # (rows, columns), a copy

class Mode(enum.Enum):
    position = 1
    force = 2

class SwitchReason(enum.Enum):
    force_segment_start = 0
    dead_zone_elapsed = 1
    hysteresis_release = 2

class SimulationStatus(enum.Enum):
    completed = 0
    left_physical_domain = 1
    diverged = 2
    cancelled = 3

class SwitchEvent:
    index: int
    phase: int
    t: float                     # [s]
    from_mode: Mode
    to_mode: Mode
    reason: SwitchReason
    dead_zone: float             # [s]
    peak_force_deviation: float  # [N]
    peak_velocity: float         # [m/s]
    acceleration_jump: float     # [m/s^2]
    peak_acceleration: float     # [m/s^2]
    peak_jerk: float             # [m/s^3]
    position_error: float        # [m]
    hold_ripple_floor: float     # [N]; S1 -> S2 only, 0 for a switch back
    window_end: float            # [s]
    window_complete: bool

class PhaseMetrics:
    index: int
    mode: Mode
    t_begin: float    # [s]
    t_end: float      # [s]
    rms_error: float  # [m] (position) or [N] (force), at the control instants
    max_error: float  # [m] or [N], over every plant sub-step

class DeadZoneDecision:
    phase: int
    t_zm: float  # [s]
    y_sp: float  # [m]
    y0: float    # [m]
    v0: float    # [m/s]
    e_F0: float  # [N]
    width: float  # [s]
    feasible: bool
    detail: str
    reinitialised: bool
    path_duration: float      # [s]
    path_min_duration: float  # [s]
    path_jerk: float          # [m/s^3]
    path_jerk_limit: float    # [m/s^3]
    residual_as_predicted: bool

class SimulationResult:
    status: SimulationStatus
    message: str
    t_event: float  # [s]
    @property
    def series(self) -> TimeSeries: ...
    switches: list[SwitchEvent]
    phases: list[PhaseMetrics]
    dead_zones: list[DeadZoneDecision]
    move_peak_jerk: float  # [m/s^3]
    seed: int
    @property
    def ok(self) -> bool: ...

def simulate(scenario: Scenario, *, seed: Optional[int] = None) -> SimulationResult: ...

# compare, compute_dead_zone and the residual analysis (bind_analysis.cc).
class SwitchPeaks:
    count: int
    force_deviation: float    # [N]
    velocity: float           # [m/s]
    acceleration_jump: float  # [m/s^2]
    acceleration: float       # [m/s^2]
    jerk: float               # [m/s^3]

class PolicyRun:
    name: str
    switching: SwitchingOptions
    status: SimulationStatus
    message: str
    switch_back: Optional[SwitchPeaks]
    switch_to_force: Optional[SwitchPeaks]
    switch_to_force_floor: Optional[float]   # [N]
    switch_to_force_excess: Optional[float]  # [N]
    switch_to_force_excess_index: Optional[int]  # SwitchEvent.index of that switch
    switch_to_force_excess_peak: Optional[float]  # [N]
    dead_zone: float   # [s]
    cycle_time: float  # [s]
    all_feasible: Optional[bool]
    residual_rests: bool
    model_within_margin: bool
    move_peak_jerk: float  # [m/s^3]
    switches: list[SwitchEvent]
    @property
    def peak_force_deviation(self) -> Optional[float]: ...  # [N]
    def within_tolerance(self, F_tol: float) -> bool: ...

def compare(scenario: Scenario, *, tuned_widths: Optional[Sequence[float]] = None,
            threads: int = 1) -> list[PolicyRun]: ...

class CycleLimit(enum.Enum):
    none = 0
    unstable_at_rest = 1
    leaves_stroke = 2
    unstable_in_band = 3
    valve_saturates = 4

class CyclePrediction:
    limit: CycleLimit
    rest_radius: float     # [1]
    excursion: float       # [m]
    band_radius: float     # [1]
    worst_position: float  # [m]
    peak_command: float    # [V]
    force_error: float     # [N]
    @property
    def passes(self) -> bool: ...

class ModelMargin:
    parameter: str
    nominal_passes: bool
    lower: float  # [1]
    upper: float  # [1]
    lower_open: bool
    upper_open: bool
    lower_limit: CycleLimit
    upper_limit: CycleLimit
    evaluations: int
    message: str

class ParameterMarginCheck:
    parameter: str
    plant: float
    model: float
    ratio: float  # [1]
    exact: bool
    margin: Optional[ModelMargin]
    inside: bool
    message: str

class ModelMarginCheck:
    force_cycles: bool
    exact: bool
    parameters: list[ParameterMarginCheck]
    actual: list[CyclePrediction]
    actual_passes: bool
    other_differences: list[str]
    inside: bool
    message: str

def check_model_margin(scenario: Scenario) -> ModelMarginCheck: ...

class RootCase(enum.Enum):
    complex = 0
    double = 1
    real = 2

class ConvergenceTime:
    @property
    def ok(self) -> bool: ...
    T: float    # [s]
    T_y: float  # [s]
    T_v: float  # [s]
    root_case: RootCase
    delta_y: float  # [m]
    delta_v: float  # [m/s]
    message: str

class AnalyticDeadZone:
    width: float  # [s]
    feasible: bool
    @property
    def y0_eff(self) -> float: ...  # [m]
    @property
    def v0_eff(self) -> float: ...  # [m/s]
    fast_time: float  # [s]
    convergence: ConvergenceTime

def compute_dead_zone(scenario: Scenario, y_sp: float, y0: float, v0: float,
                      e_F0: float = 0.0) -> tuple[AnalyticDeadZone, str]: ...

class ResidualLoad:
    M: float  # [kg]
    b: float  # [N s/m]
    k: float  # [N/m]
    def __init__(self, M: float = ..., b: float = ..., k: float = ...) -> None: ...

def convergence_time(load: ResidualLoad, eps_y: float, eps_v: float, eps_F: float, y0: float,
                     v0: float) -> ConvergenceTime: ...

class ResidualRest(enum.Enum):
    no_friction = 0
    stops = 1
    creeps = 2
    limit_cycle = 3
    relaxation = 4

class FrictionAnalysis:
    c: float             # [1]
    horizon: float       # [s]
    felt_coulomb: float  # [N]
    felt_static: float   # [N]
    load: ResidualLoad
    band: float            # [m]
    damping_margin: float  # [N s/m]
    rest: ResidualRest
    cycle_velocity: float  # [m/s]
    cycle_position: float  # [m]
    cycle_force: float     # [N]
    message: str

def analyse_phase_friction(scenario: Scenario) -> list[tuple[int, float, FrictionAnalysis]]: ...

# identify (bind_identify.cc).
class LogError(ValueError): ...

class IdentificationStatus(enum.Enum):
    converged = 0
    no_convergence = 1
    not_identifiable = 2
    at_bound = 3
    failed = 4
    cancelled = 5

class ParameterEstimate:
    name: str
    unit: str
    free: bool
    initial: float   # [unit]
    value: float     # [unit]
    std_error: float  # [unit]
    ci_lower: float  # [unit]
    ci_upper: float  # [unit]
    identifiable: bool
    at_bound: bool
    @property
    def bounds(self) -> tuple[float, float]: ...  # [unit]
    robust_std_error: float  # [unit]
    robust_ci_lower: float   # [unit]
    robust_ci_upper: float   # [unit]
    windows_agree: bool
    ci_contradicted: str         # '' where the log's windows do not contradict the interval
    robust_ci_contradicted: str  # '' where windows_agree
    ci_clipped: bool
    robust_ci_clipped: bool

class ChannelFit:
    name: str
    unit: str
    rms: float          # [unit]
    nrmse: float        # [1]
    fit_percent: float  # [%]

class Discontinuity:
    sample: int
    t: float        # [s]
    channel: str
    jump: float     # [unit of the channel; s for t]
    z: float        # [1]
    message: str

class LogRecord:
    first: int
    last: int
    t_begin: float  # [s]
    t_end: float    # [s]
    used: bool

class IdentificationResult:
    status: IdentificationStatus
    message: str
    parameters: list[ParameterEstimate]
    plant: PlantParams
    channels: list[ChannelFit]
    not_identifiable: list[str]
    at_bound: list[str]
    iterations: int
    solve_time: float  # [s]
    samples_used: int
    discontinuities: list[Discontinuity]
    records: list[LogRecord]
    records_split: bool
    correlation: npt.NDArray[np.float64]  # [1] n_free x n_free
    @property
    def fits(self) -> bool: ...
    @property
    def warnings(self) -> list[str]: ...
    @property
    def usable(self) -> bool: ...
    @property
    def trusted(self) -> bool: ...
    def parameter(self, name: str) -> ParameterEstimate: ...
    def brief_report(self) -> str: ...

def identify(log: Union[str, os.PathLike[str], dict[str, npt.ArrayLike]], *,
             plant: Optional[PlantParams] = None, free: Optional[Sequence[str]] = None,
             units: dict[str, str] = {}, dt: float = 0.0,
             bounds: dict[str, tuple[float, float]] = {},
             method: str = "shooting", zoh: bool = False,
             reference_instrument: bool = False, sigma_F: Optional[float] = None,
             max_iterations: Optional[int] = None, half_window: Optional[int] = None,
             loss: str = "none", windows: Optional[int] = None,
             filter_check: Optional[int] = None, sampling_check: bool = True,
             iv_lag: int = 0, iv_past: Optional[int] = None,
             discontinuity_check: bool = True, skip: int = 0, no_header: bool = False,
             delimiter: str = "auto", map: Union[str, Sequence[str], None] = None,
             mat_var: Union[str, Sequence[str], None] = None,
             mat_matrix: str = "") -> IdentificationResult: ...

# tune (bind_tune.cc).
class TuneStatus(enum.Enum):
    converged = 0
    max_evaluations = 1
    max_time = 2
    roundoff_limited = 3
    infeasible = 4
    cancelled = 5
    evaluation_failed = 6
    solver_failed = 7
    not_run = 8

class DeadZoneReport:
    scenario: int
    phase: int
    switch_index: int
    analytic_width: float      # [s]
    analytic_feasible: bool
    analytic_detail: str
    minimal_width: float       # [s]
    minimal_found: bool
    peak_at_minimal: float     # [N]
    peak_below_minimal: float  # [N]
    tuned_width: float         # [s]
    peak: float                # [N]
    entry_peak: float          # [N]
    entry_floor: float         # [N]
    entry_within: bool

class DeadZoneSearchResult:
    status: TuneStatus
    message: str
    dead_zones: list[DeadZoneReport]  # scenario-major, then phase
    simulations: int
    wall_time: float  # [s]

class TuneResult:
    status: TuneStatus
    message: str
    seed: int
    algorithm: str
    variable_names: list[str]
    variable_units: list[str]
    x_initial: list[float]
    x_best: list[float]
    objective_initial: float  # [s]
    objective_best: float     # [s]
    best_feasible: bool
    gains_before: ControllerOptions
    gains_after: ControllerOptions
    dead_zones: list[DeadZoneReport]
    evaluations: int
    simulations: int
    wall_time: float  # [s]
    def brief_report(self) -> str: ...

def tune(scenario: Scenario, *, stiffness: Optional[Sequence[float]] = None,
         max_evaluations: int = 150, seed: int = 1, threads: int = 0, search_widths: bool = True,
         max_time: float = 0.0) -> TuneResult: ...
def find_minimal_dead_zones(scenario: Scenario, *, stiffness: Optional[Sequence[float]] = None,
                            threads: int = 0) -> DeadZoneSearchResult: ...

class GridPoint:
    stiffness: float        # [N/m]
    frequency_scale: float  # [1]
    amplitude_scale: float  # [1]

class GridMarginCheck:
    index: int
    grid: GridPoint
    name: str
    check: ModelMarginCheck

class TunedMarginCheck:
    tuned: ModelMarginCheck
    grid: list[GridMarginCheck]
    trustworthy: bool
    first_outside: Optional[int]  # None: trustworthy; -1: the tuned scenario; else grid index
    outside: str
    message: str

def check_tuned_model_margin(scenario: Scenario, *, stiffness: Optional[Sequence[float]] = None,
                             frequency_scale: Sequence[float] = (1.0,),
                             amplitude_scale: Sequence[float] = (1.0,)) -> TunedMarginCheck: ...

# verify, commission (bind_commission.cc).
class Verdict(enum.Enum):
    holds = 0
    falsified = 1
    inconclusive = 2

class VerificationRow:
    bound: str
    residual_model: str
    verdict: Verdict
    margin: float  # [margin_unit]
    margin_unit: str
    worst_case: str
    starts: int
    converged: int

class VerificationReport:
    method: str
    rows: list[VerificationRow]
    cancelled: bool  # a Ctrl-C (stop request) ended it: rows are missing

def verify(scenario: Scenario, *, stiffness_factors: Sequence[float] = (0.8, 1.0, 1.25),
           threads: int = 2, method: str = "ipopt") -> VerificationReport: ...

class StepState(enum.Enum):
    not_run = 0
    done = 1
    failed = 2

class StepOutcome:
    @property
    def step(self) -> str: ...
    state: StepState
    message: str

class CriterionResult:
    criterion: str
    value: float  # [unit]
    limit: float  # [unit]
    unit: str
    evaluated: bool
    passed: bool
    cause: str  # why it failed or was not evaluated, what to change; "" otherwise

class CommissionRun:
    @property
    def ok(self) -> bool: ...
    @property
    def message(self) -> str: ...
    steps: list[StepOutcome]
    identification: Optional[IdentificationResult]
    identified: Scenario
    tune: Optional[TuneResult]
    dead_zone_search: Optional[DeadZoneSearchResult]  # the minimal widths, when not tuned
    gains_before: ControllerOptions
    gains_after: ControllerOptions
    verification: Optional[VerificationReport]
    program: Optional[SimulationResult]
    policies: Optional[list[PolicyRun]]
    @property
    def specification(self) -> list[CriterionResult]: ...

def commission(log: Union[str, os.PathLike[str], dict[str, npt.ArrayLike]], *,
               bench: Optional[Scenario] = None, units: dict[str, str] = {}, dt: float = 0.0,
               seed: int = 1, tune_gains: bool = False, threads: int = 2,
               free: Optional[Sequence[str]] = None,
               out: Optional[Union[str, os.PathLike[str]]] = None,
               timestamp: Optional[str] = None, skip: int = 0, no_header: bool = False,
               delimiter: str = "auto", map: Union[str, Sequence[str], None] = None,
               mat_var: Union[str, Sequence[str], None] = None,
               mat_matrix: str = "") -> CommissionRun: ...
