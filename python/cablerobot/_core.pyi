# Type stub of the private C++ module cablerobot._core (each layer adds its entries).
from typing import Any, ClassVar, Dict, Iterator, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

# ---- model (bindings/model.cpp) --------------------------------------------------------
class RobotFileError(ValueError): ...
class PulleyPoseError(RuntimeError): ...

class Robot:
    @staticmethod
    def from_toml(text: str, source: str = ...) -> Robot: ...
    @property
    def name(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def description_text(self) -> str: ...
    @property
    def toml(self) -> str: ...
    @property
    def num_bodies(self) -> int: ...
    @property
    def num_coordinates(self) -> int: ...
    @property
    def num_cables(self) -> int: ...
    @property
    def home(self) -> np.ndarray: ...
    @property
    def gravity(self) -> np.ndarray: ...
    @property
    def body_names(self) -> List[str]: ...
    @property
    def body_masses(self) -> List[float]: ...
    @property
    def body_inertias(self) -> List[np.ndarray]: ...
    @property
    def cable_names(self) -> List[str]: ...
    @property
    def cable_routes(self) -> List[List[str]]: ...
    @property
    def cable_route_bodies(self) -> List[List[int]]: ...
    @property
    def cable_pulleys(self) -> List[Optional[Dict[str, Any]]]: ...
    @property
    def cable_route_pulleys(self) -> List[List[Dict[str, Any]]]: ...
    @property
    def motors(self) -> List[Motor]: ...
    @property
    def limits(self) -> Limits: ...
    @property
    def payload_body(self) -> int: ...
    @property
    def payload_inertia_per_kg(self) -> np.ndarray: ...
    @property
    def end_effector(self) -> int: ...
    def cable_lengths(self, X: npt.ArrayLike) -> np.ndarray: ...
    def cable_jacobian(self, X: npt.ArrayLike) -> np.ndarray: ...
    def cable_jacobian_rate(self, X: npt.ArrayLike, Xd: npt.ArrayLike) -> np.ndarray: ...
    def cable_points(self, X: npt.ArrayLike) -> List[np.ndarray]: ...
    def free_segments(self, X: npt.ArrayLike) -> List[np.ndarray]: ...
    def pulley_states(self, X: npt.ArrayLike, Xd: npt.ArrayLike) -> List[Dict[str, Any]]: ...
    def motor_speeds(self, X: npt.ArrayLike, Xd: npt.ArrayLike) -> np.ndarray: ...
    def torque_limits(self, speeds: npt.ArrayLike) -> np.ndarray: ...
    def mass_matrix(self, X: npt.ArrayLike, payload: float = ...) -> np.ndarray: ...
    def forward_dynamics(
        self, X: npt.ArrayLike, Xd: npt.ArrayLike, tau: npt.ArrayLike, payload: float = ...
    ) -> np.ndarray: ...
    def forward_dynamics_tensions(
        self, X: npt.ArrayLike, Xd: npt.ArrayLike, T: npt.ArrayLike, payload: float = ...
    ) -> np.ndarray: ...
    def inverse_dynamics(
        self, X: npt.ArrayLike, Xd: npt.ArrayLike, Xdd: npt.ArrayLike, payload: float = ...
    ) -> InverseDynamicsResult: ...
    def static_tensions(self, X: npt.ArrayLike, payload: float = ...) -> np.ndarray: ...
    def tensions_from_torques(
        self, X: npt.ArrayLike, Xd: npt.ArrayLike, Xdd: npt.ArrayLike, tau: npt.ArrayLike
    ) -> np.ndarray: ...
    def wrench_condition_number(self, X: npt.ArrayLike) -> float: ...
    def evaluate(
        self, X: npt.ArrayLike, Xd: npt.ArrayLike, payload: float = ...
    ) -> ModelEvaluation: ...

def load_robot(name_or_path: str) -> Robot: ...
def builtin_robot_names() -> List[str]: ...
def builtin_robot_toml(name: str) -> str: ...

# ---- solvers (bindings/solvers.cpp) ----------------------------------------------------
class CareError(RuntimeError): ...

class CareOptions:
    fields: ClassVar[Tuple[str, ...]]
    def __init__(
        self,
        *,
        tolerance: float = ...,
        max_iterations: int = ...,
        max_refinements: int = ...,
        balance: bool = ...,
        reuse_schur: bool = ...,
        extrapolate: bool = ...,
        estimate_accuracy: bool = ...,
        accuracy_threshold: float = ...,
        keep_previous_on_failure: bool = ...,
    ) -> None: ...
    def _asdict(self) -> Dict[str, Any]: ...
    @property
    def tolerance(self) -> float: ...
    @property
    def max_iterations(self) -> int: ...
    @property
    def max_refinements(self) -> int: ...
    @property
    def balance(self) -> bool: ...
    @property
    def reuse_schur(self) -> bool: ...
    @property
    def extrapolate(self) -> bool: ...
    @property
    def estimate_accuracy(self) -> bool: ...
    @property
    def accuracy_threshold(self) -> float: ...
    @property
    def keep_previous_on_failure(self) -> bool: ...

class CareInfo:
    fields: ClassVar[Tuple[str, ...]]
    def __init__(self, **fields: Any) -> None: ...
    def _asdict(self) -> Dict[str, Any]: ...
    @property
    def relative_residual(self) -> float: ...
    @property
    def iterations(self) -> int: ...
    @property
    def refinements(self) -> int: ...
    @property
    def closed_loop_factorizations(self) -> int: ...
    @property
    def warm_start(self) -> bool: ...
    @property
    def predicted(self) -> bool: ...
    @property
    def initial_residual(self) -> float: ...
    @property
    def schur_method(self) -> bool: ...
    @property
    def fallback(self) -> bool: ...
    @property
    def fallback_reason(self) -> CareFallback: ...
    @property
    def closed_loop_abscissa(self) -> float: ...
    @property
    def lyapunov_certified(self) -> bool: ...
    @property
    def hamiltonian_gap(self) -> float: ...
    @property
    def u11_rcond(self) -> float: ...
    @property
    def asymmetry(self) -> float: ...
    @property
    def balance_spread(self) -> float: ...
    @property
    def condition_estimate(self) -> float: ...
    @property
    def forward_error_bound(self) -> float: ...
    @property
    def accuracy_limited(self) -> bool: ...
    @property
    def kept_previous(self) -> bool: ...

def solve_care(
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    Q: npt.ArrayLike,
    R: npt.ArrayLike,
    options: CareOptions = ...,
    E: Optional[npt.ArrayLike] = ...,
    S: Optional[npt.ArrayLike] = ...,
) -> Tuple[np.ndarray, CareInfo]: ...

class CareSolver:
    def __init__(self, options: CareOptions = ...) -> None: ...
    def solve(
        self,
        A: npt.ArrayLike,
        B: npt.ArrayLike,
        Q: npt.ArrayLike,
        R: npt.ArrayLike,
        X0: Optional[npt.ArrayLike] = ...,
    ) -> np.ndarray: ...
    def solve_cold(
        self, A: npt.ArrayLike, B: npt.ArrayLike, Q: npt.ArrayLike, R: npt.ArrayLike
    ) -> np.ndarray: ...
    @property
    def solution(self) -> Optional[np.ndarray]: ...
    @property
    def gain(self) -> Optional[np.ndarray]: ...
    @property
    def info(self) -> CareInfo: ...
    @property
    def has_solution(self) -> bool: ...
    @property
    def options(self) -> CareOptions: ...
    def closed_loop_abscissa(self) -> float: ...
    def reset(self) -> None: ...

# ---- simulation and control (bindings/simulation.cpp) ---------------------------------

class SimulationError(RuntimeError): ...
class ControlError(SimulationError): ...

class Trajectory:
    @property
    def num_coordinates(self) -> int: ...
    @property
    def duration(self) -> float: ...
    def breakpoints(self) -> List[float]: ...
    def evaluate(self, t: npt.ArrayLike) -> Tuple[np.ndarray, np.ndarray, np.ndarray]: ...

def _sampled_trajectory(t: npt.ArrayLike, X: npt.ArrayLike, boundary: str = ...) -> Trajectory: ...
def paper_path_defaults() -> Dict[str, Any]: ...
def _paper_path(
    robot: Robot,
    rotation: bool,
    middle: str,
    middle_offset: npt.ArrayLike,
    middle_scale: float,
    duration: float,
    radius: float,
    center: npt.ArrayLike,
    middle_trajectory: Optional[Trajectory] = ...,
    uniform: bool = ...,
) -> Trajectory: ...
def _retimed_trajectory(path: Trajectory, s: npt.ArrayLike, speed: npt.ArrayLike) -> Trajectory: ...
def _retimed_times(
    path: Trajectory, s: npt.ArrayLike, speed: npt.ArrayLike, t: npt.ArrayLike
) -> Tuple[np.ndarray, np.ndarray]: ...
def _retime_coefficients(
    robot: Robot, path: Trajectory, s: npt.ArrayLike, payload: float
) -> Dict[str, Any]: ...
def _sample_inverse_dynamics(
    robot: Robot, trajectory: Trajectory, t: npt.ArrayLike, payload: float
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]: ...
def _retime_speed_caps(
    A: npt.ArrayLike, B: npt.ArrayLike, G: npt.ArrayLike, C: npt.ArrayLike, scale: npt.ArrayLike
) -> np.ndarray: ...
def _retime_passes(
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    G: npt.ArrayLike,
    C: npt.ArrayLike,
    scale: npt.ArrayLike,
    caps: npt.ArrayLike,
    delta: float,
    x_start: float,
    x_end: float,
    candidates: int,
    end_tolerance: float,
) -> Dict[str, Any]: ...

# The closed loop one control period per step (bindings/stepper.cpp; cablerobot.gym).
class _ClosedLoopStepper:
    def __init__(
        self,
        robot: Robot,
        trajectory: Trajectory,
        controller: Dict[str, Any],
        constraints: Constraints,
        control_rate: float,
        duration: float,
        rtol: float = ...,
        atol: float = ...,
        atol_velocity: float = ...,
        max_steps: int = ...,
    ) -> None: ...
    def reset(self, x0: npt.ArrayLike, payload: float, model_payload: float) -> None: ...
    # (broken constraint or None, its limit, x, [X_d; X_d'], applied tau, controller tau,
    # position error, torque margin, smallest tension, cable clearance)
    def step(
        self, input: npt.ArrayLike, residual: bool
    ) -> Tuple[
        Optional[str],
        float,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        float,
        float,
        float,
        float,
    ]: ...
    @property
    def state(self) -> np.ndarray: ...
    @property
    def desired_state(self) -> np.ndarray: ...
    @property
    def time(self) -> float: ...
    @property
    def num_steps(self) -> int: ...
    @property
    def steps_taken(self) -> int: ...
    @property
    def period(self) -> float: ...
    @property
    def limits(self) -> Limits: ...
    @property
    def reports(self) -> List[ConstraintReport]: ...

# The field list of the run settings (simulation/run_settings.hpp): per field its name, the
# table and key in scenario/study files (table None: not in files), check and doc.
RUN_SETTING_FIELDS: Tuple[Dict[str, Any], ...]

def check_run_settings(settings: SimulationSettings, names: Sequence[str], where: str) -> None: ...

# The samples by name (arrays) and the run's typed values (RunSummary, LimitViolation or
# None, TimingStatistics, ControllerDiagnostics, CvodeStatistics, ConstraintReport list).
def _simulate(
    robot: Robot,
    trajectory: Trajectory,
    controller: Union[Dict[str, Any], ControllerSettings],
    settings: SimulationSettings,
) -> Dict[str, Any]: ...
def _simulate_with_model(
    plant: Robot,
    model: Robot,
    trajectory: Trajectory,
    controller: Union[Dict[str, Any], ControllerSettings],
    settings: SimulationSettings,
) -> Dict[str, Any]: ...

# Scenario files (bindings/scenario.cpp): the C++ reader, one typed value.
def parse_scenario(
    text: str,
    source: str,
    base_directory: str,
    robot: Robot,
    other_keys: Sequence[str] = ...,
) -> Scenario: ...
def read_scenario(path: str, robot: Robot) -> Scenario: ...
def scenario_trajectory(robot: Robot, spec: TrajectorySpec) -> Trajectory: ...
def sdre_matrices(
    robot: Robot, x: npt.ArrayLike, payload: float = ..., gravity_factor_min_height: float = ...
) -> Tuple[np.ndarray, np.ndarray]: ...
def integral_coordinates(robot: Robot, coordinates: Sequence[str]) -> List[int]: ...
def augmented_matrices(
    A: npt.ArrayLike, B: npt.ArrayLike, coordinates: Sequence[int]
) -> Tuple[np.ndarray, np.ndarray]: ...
def sample_column_names(robot: Robot) -> List[str]: ...

class OutputError(OSError): ...

def _check_output_path(path: str, function: str) -> None: ...
def _write_csv(path: str, columns: List[str], table: npt.ArrayLike) -> None: ...
def _read_input_file(path: str, what: str, max_bytes: int) -> bytes: ...

MAX_CONFIG_FILE_BYTES: int
MAX_CSV_FILE_BYTES: int

# ---- toolkit (bindings/toolkit.cpp) ----------------------------------------------------
def tension_bounds(robot: Robot) -> Tuple[np.ndarray, np.ndarray]: ...
def tension_method(robot: Robot) -> str: ...
def free_coordinates(robot: Robot) -> List[int]: ...
def distribute_tensions(
    robot: Robot, X: npt.ArrayLike, wrench: npt.ArrayLike, method: str = ...
) -> Tuple[np.ndarray, Dict[str, Any]]: ...
def inverse_dynamics_status(
    robot: Robot,
    X: npt.ArrayLike,
    Xd: npt.ArrayLike,
    Xdd: npt.ArrayLike,
    payload: float = ...,
    method: str = ...,
) -> Tuple[np.ndarray, np.ndarray, Dict[str, Any]]: ...
def solve_distribution(
    method: str,
    L: npt.ArrayLike,
    w: npt.ArrayLike,
    lower: npt.ArrayLike,
    upper: npt.ArrayLike,
    reference: npt.ArrayLike,
    weights: npt.ArrayLike,
) -> Tuple[np.ndarray, bool, int, bool, bool, str]: ...
def forward_kinematics(
    robot: Robot,
    lengths: npt.ArrayLike,
    guess: npt.ArrayLike,
    max_iterations: int = ...,
    tolerance: float = ...,
    starts: int = ...,
    spread_position: float = ...,
    spread_angle: float = ...,
    seed: int = ...,
) -> Dict[str, Any]: ...
def analyse_workspace(
    robot: Robot,
    poses: npt.ArrayLike,
    payload_min: float = ...,
    payload_max: float = ...,
    body: int = ...,
    acceleration_box: npt.ArrayLike = ...,
    wrench_box: npt.ArrayLike = ...,
    method: str = ...,
    capacity: bool = ...,
    capacity_max: float = ...,
    capacity_tolerance: float = ...,
    threads: int = ...,
) -> Dict[str, Any]: ...

DEFAULT_GRAVITY_FACTOR_MIN_HEIGHT: float
DEFAULT_INTEGRAL_WEIGHT: float
DEFAULT_ESTIMATOR_FORGETTING_TIME: float
DEFAULT_ESTIMATOR_PRIOR_WEIGHT: float
DEFAULT_STATE_WEIGHT: float
DEFAULT_INPUT_WEIGHT: float
DEFAULT_COMPUTED_TORQUE_FREQUENCY: float

def expand_weight(given: npt.ArrayLike, size: int, field: str) -> np.ndarray: ...
def expand_gains(given: npt.ArrayLike, size: int, field: str) -> np.ndarray: ...

# ---- constraints (bindings/simulation.cpp) ---------------------------------------------
def evaluate_constraints(result: Any, constraints: Constraints) -> List[ConstraintReport]: ...

# --- value classes (generated by scripts/value_stubs.py; do not edit) ---
class _Enum:
    @property
    def name(self) -> str: ...
    @property
    def value(self) -> int: ...

class AntiWindup(_Enum):
    conditional: AntiWindup
    none: AntiWindup
    __members__: Dict[str, AntiWindup]

class CareFallback(_Enum):
    none: CareFallback
    not_stabilising: CareFallback
    not_converged: CareFallback
    lyapunov_failed: CareFallback
    __members__: Dict[str, CareFallback]

class Constraint(_Enum):
    torque: Constraint
    accuracy: Constraint
    tension: Constraint
    interference: Constraint
    __members__: Dict[str, Constraint]

class ControllerType(_Enum):
    sdre: ControllerType
    lqr: ControllerType
    open_loop: ControllerType
    computed_torque: ControllerType
    __members__: Dict[str, ControllerType]

class ElasticMeasurement(_Enum):
    state: ElasticMeasurement
    encoders: ElasticMeasurement
    __members__: Dict[str, ElasticMeasurement]

class GainHold(_Enum):
    zero_order: GainHold
    first_order: GainHold
    __members__: Dict[str, GainHold]

class MiddleMotion(_Enum):
    fixed: MiddleMotion
    follow: MiddleMotion
    samples: MiddleMotion
    __members__: Dict[str, MiddleMotion]

class MotorCoupling(_Enum):
    locked: MotorCoupling
    free: MotorCoupling
    __members__: Dict[str, MotorCoupling]

class SplineBoundary(_Enum):
    natural: SplineBoundary
    clamped: SplineBoundary
    __members__: Dict[str, SplineBoundary]

class TensionMethod(_Enum):
    nearest: TensionMethod
    closed_form: TensionMethod
    qp: TensionMethod
    __members__: Dict[str, TensionMethod]

class TimingMode(_Enum):
    continuous: TimingMode
    exact: TimingMode
    sampled: TimingMode
    __members__: Dict[str, TimingMode]

class TrajectoryType(_Enum):
    paper_path: TrajectoryType
    samples: TrajectoryType
    __members__: Dict[str, TrajectoryType]

class _ValueClass:
    _fields: Tuple[str, ...]
    def __init__(self, **fields: Any) -> None: ...
    def __iter__(self) -> Iterator[Any]: ...
    def __getitem__(self, name: str) -> Any: ...
    def keys(self) -> Tuple[str, ...]: ...
    def _asdict(self) -> Dict[str, Any]: ...

class CableEvent(_ValueClass):
    time: float
    cable: int
    slack: bool

class ConstraintReport(_ValueClass):
    constraint: Constraint
    active: bool
    limit: float
    worst: WorstSample
    violated: bool
    first_violation: WorstSample
    margin: np.ndarray
    @property
    def excess(self) -> float: ...

class Constraints(_ValueClass):
    torque: bool
    accuracy: bool
    tension: bool
    interference: bool
    max_tracking_error: Optional[float]
    min_tension: Optional[float]
    min_cable_distance: Optional[float]
    def validate(self) -> None: ...
    def resolve(self, robot: Robot) -> Dict[str, float]: ...

class ControllerDiagnostics(_ValueClass):
    gain_updates: int
    care_fallbacks: int
    care_iterations: int
    max_care_residual: float
    gravity_terms_dropped: int
    state_advances: int
    integral_frozen: int
    estimator_skipped: int
    estimate_clamped: int
    model_payload: float
    gain_solves_skipped: int
    max_skip_error_estimate: float

class ControllerSettings(_ValueClass):
    type: ControllerType
    model_payload: float
    Q: np.ndarray
    R: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    gravity_factor_min_height: float
    integral: IntegralActionSettings
    estimator: PayloadEstimatorSettings

class CvodeStatistics(_ValueClass):
    steps: int
    rhs_evaluations: int
    jacobian_rhs_evaluations: int
    jacobian_evaluations: int
    linear_solver_setups: int
    nonlinear_iterations: int
    nonlinear_convergence_failures: int
    error_test_failures: int
    reinitialisations: int

class ElasticResult(_ValueClass):
    t: np.ndarray
    X: np.ndarray
    Xd: np.ndarray
    beta: np.ndarray
    beta_dot: np.ndarray
    tensions: np.ndarray
    stretch: np.ndarray
    torques: np.ndarray
    X_desired: np.ndarray
    x_measured: np.ndarray
    unstretched_reference: np.ndarray
    events: List[CableEvent]
    integrator: CvodeStatistics
    root_evaluations: int

class ElasticSettings(_ValueClass):
    duration: float
    output_dt: float
    payload: float
    rtol: float
    atol: float
    atol_velocity: float
    axial_stiffness: np.ndarray
    axial_damping: np.ndarray
    max_steps: int
    gain_rate: float
    measurement: ElasticMeasurement
    stretch_compensation: bool
    model_axial_stiffness: np.ndarray
    measurement_noise_angle: float
    measurement_noise_rate: float
    noise_seed: int

class IntegralActionSettings(_ValueClass):
    enabled: bool
    coordinates: List[str]
    weights: np.ndarray
    anti_windup: AntiWindup

class InverseDynamicsResult(_ValueClass):
    torques: np.ndarray
    tensions: np.ndarray
    status: TensionStatus

class LimitViolation(_ValueClass):
    constraint: Constraint
    limit: str
    time: float
    value: float
    limit_value: float
    index: int
    index2: int

class Limits(_ValueClass):
    min_tension: float
    min_cable_distance: float
    max_tracking_error: float

class ModelEvaluation(_ValueClass):
    lengths: np.ndarray
    L: np.ndarray
    Ldot: np.ndarray
    M: np.ndarray
    h: np.ndarray
    D: np.ndarray
    Mt: np.ndarray
    Nt: np.ndarray
    coriolis: np.ndarray

class Motor(_ValueClass):
    drum_radius: float
    rotor_inertia: float
    damping: float
    stall_torque: float
    free_speed: float
    def torque_limit(self, speed: float) -> float: ...

class NaturalModes(_ValueClass):
    eigenvalues: np.ndarray
    frequencies: np.ndarray
    shapes: np.ndarray
    motors: MotorCoupling

class PaperPathSettings(_ValueClass):
    rotation: bool
    middle: MiddleMotion
    middle_offset: np.ndarray
    middle_scale: float
    duration: float
    radius: float
    center: np.ndarray
    uniform: bool

class PayloadEstimatorSettings(_ValueClass):
    enabled: bool
    forgetting_time: float
    prior_weight: float

class RunSummary(_ValueClass):
    max_position_error: WorstSample
    min_torque_margin: WorstSample
    min_tension: WorstSample
    min_cable_distance: WorstSample
    max_abs_torque: WorstSample

class SagReport(_ValueClass):
    tensions: np.ndarray
    end_tensions: np.ndarray
    horizontal_forces: np.ndarray
    sag: np.ndarray
    sag_ratio: np.ndarray
    end_angle: np.ndarray
    start_angle: np.ndarray
    unstrained_length: np.ndarray
    chord: np.ndarray
    straight_tensions: np.ndarray
    status: TensionStatus
    iterations: int

class SaggingCable(_ValueClass):
    H: float
    V_start: float
    V_end: float
    T_start: float
    T_end: float
    unstrained_length: float
    start_tangent: np.ndarray
    end_tangent: np.ndarray
    sag: float
    start_angle: float
    end_angle: float
    plane_stiffness: np.ndarray
    stiffness: np.ndarray
    iterations: int

class Scenario(_ValueClass):
    source: str
    controller: ControllerSettings
    trajectory: TrajectorySpec
    simulation: SimulationSettings
    model_payload_given: bool
    output: str

class SimulationSettings(_ValueClass):
    payload: float
    duration: float
    timing: TimingMode
    gain_rate: float
    control_rate: float
    output_dt: float
    rtol: float
    atol: float
    atol_velocity: float
    constraints: Constraints
    stop_on_violation: bool
    restart_at_gain_update: bool
    gain_hold: GainHold
    max_gain_interval: float
    gain_tolerance: float
    initial_state: np.ndarray
    max_steps: int
    max_step: float
    saturate_motors: bool
    measurement_noise_position: float
    measurement_noise_velocity: float
    noise_seed: int
    measurement_delay: float
    computation_delay: bool

class StiffnessMatrices(_ValueClass):
    elastic: np.ndarray
    geometric: np.ndarray
    gravity: np.ndarray
    total: np.ndarray
    cable_stiffness: np.ndarray
    unstretched_length: np.ndarray
    lengths: np.ndarray

class TensionStatus(_ValueClass):
    feasible: bool
    method: TensionMethod
    cable: int
    upper: bool
    bound: float
    value: float
    proven: bool
    def describe(self, cable_names: List[str] = ...) -> str: ...

class TimingStatistics(_ValueClass):
    count: int
    median_us: float
    p99_us: float
    max_us: float
    mean_us: float

class TorqueClippingSummary(_ValueClass):
    max: WorstSample
    clipped_samples: int
    first_time: float

class TrajectorySpec(_ValueClass):
    type: TrajectoryType
    paper: PaperPathSettings
    middle_file: str
    file: str
    boundary: SplineBoundary

class WorstSample(_ValueClass):
    value: float
    time: float
    index: int
    index2: int

# --- end of value classes ---

class CableContact:
    @property
    def distance(self) -> float: ...
    @property
    def cable_a(self) -> int: ...
    @property
    def cable_b(self) -> int: ...
    @property
    def segment_a(self) -> int: ...
    @property
    def segment_b(self) -> int: ...
    @property
    def point_a(self) -> np.ndarray: ...
    @property
    def point_b(self) -> np.ndarray: ...

def cable_contacts(robot: Robot, X: npt.ArrayLike, max_distance: float) -> List[CableContact]: ...

# ---- capacity along a path (bindings/capacity.cpp) -------------------------------------
class CapacityBinding:
    constraint: str
    index: int
    time: float
    side: int
    value_at_zero: float
    slope: float
    limit: float

class PathCapacity:
    status: str
    payload: float
    binding: CapacityBinding
    binding_bound: float
    samples: int
    samples_evaluated: int
    min_cable_distance: float
    min_cable_distance_time: float
    cable_a: int
    cable_b: int
    min_cable_distance_limit: float
    min_tension_limit: float
    max_speed_ratio: float
    min_lengths: np.ndarray
    max_lengths: np.ndarray
    interference_ok: bool
    t: np.ndarray
    torque_margin: np.ndarray
    tension_margin: np.ndarray
    torque0: np.ndarray
    torque_slope: np.ndarray
    tension0: np.ndarray
    tension_slope: np.ndarray
    envelope: np.ndarray
    cable_distance: np.ndarray

def _path_capacity(
    robot: Robot,
    trajectory: Trajectory,
    sample_dt: float,
    duration: float,
    stride: int,
    refine_fraction: float,
    binding_tolerance: float,
    torque: bool,
    tension: bool,
    min_tension: float,
    min_cable_distance: float,
    record_margins: bool,
) -> PathCapacity: ...
def _capacity_sample_times(duration: float, dt: float) -> np.ndarray: ...

# ---- elastic cables (bindings/elastic.cpp) ---------------------------------------------
def cable_axial_stiffness(robot: Robot) -> np.ndarray: ...
def cable_axial_damping(robot: Robot) -> np.ndarray: ...
def cable_length_hessians(robot: Robot, X: np.ndarray) -> List[np.ndarray]: ...
def stiffness_matrices(
    robot: Robot, X: np.ndarray, T: np.ndarray, EA: np.ndarray, payload: float = ...
) -> StiffnessMatrices: ...
def natural_modes(
    robot: Robot,
    X: np.ndarray,
    T: np.ndarray,
    EA: np.ndarray,
    payload: float = ...,
    motors: MotorCoupling = ...,
) -> NaturalModes: ...
def _simulate_elastic(
    plant: Robot,
    model: Optional[Robot],
    trajectory: Trajectory,
    controller: Dict[str, Any],
    settings: ElasticSettings,
) -> ElasticResult: ...

# ---- cables with weight (bindings/sag.cpp) ---------------------------------------------
class CatenaryError(RuntimeError): ...

def has_cable_weight(robot: Robot) -> bool: ...
def sag_report(robot: Robot, X: np.ndarray, payload: float = ...) -> SagReport: ...
def sagging_cable(
    start: np.ndarray, end: np.ndarray, gravity: np.ndarray, tension: float, EA: float, w: float
) -> SaggingCable: ...
