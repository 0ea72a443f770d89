"""The admittance law and the force filter, against a simulated stiff contact."""

import numpy as np

from drawbot.control.admittance import AdmittanceGains, NormalAdmittance
from drawbot.control.force import ForceFilter, ForceFilterConfig, axial_contact_force

DT = 1.0 / 240.0


def _press(surface_depth_m: float, stiffness_n_per_m: float = 8000.0, seconds: float = 3.0,
           noise: float = 0.05, seed: int = 0) -> tuple[np.ndarray, NormalAdmittance]:
    """Commanded depth vs a spring surface at ``surface_depth_m`` (the arm is the spring)."""
    rng = np.random.default_rng(seed)
    adm = NormalAdmittance(AdmittanceGains(target_n=3.0, gain=0.01), depth=0.0)
    filt = ForceFilter(DT, ForceFilterConfig(measurement_sigma=noise))
    forces = []
    for _ in range(int(seconds / DT)):
        true_f = max(0.0, stiffness_n_per_m * (adm.depth - surface_depth_m))
        f = filt.update(true_f + rng.normal(0.0, noise))
        adm.update(f, DT)
        forces.append(true_f)
    return np.array(forces), adm


def test_settles_to_the_target_force_within_a_second() -> None:
    forces, _ = _press(0.0)
    settled = forces[int(1.0 / DT):]
    assert np.all(np.abs(settled - 3.0) < 0.3), (settled.min(), settled.max())


def test_finds_a_surface_displaced_by_3mm() -> None:
    forces, adm = _press(0.003, seconds=3.0)
    assert abs(forces[-1] - 3.0) < 0.3
    assert abs(adm.depth - (0.003 + 3.0 / 8000.0)) < 2e-4


def test_depth_speed_is_limited() -> None:
    adm = NormalAdmittance(AdmittanceGains(target_n=3.0, gain=10.0, max_speed=0.01))
    before = adm.depth
    adm.update(0.0, DT)
    assert abs(adm.depth - before) <= 0.01 * DT + 1e-12


def test_kalman_filter_cuts_sensor_noise() -> None:
    rng = np.random.default_rng(1)
    filt = ForceFilter(DT, ForceFilterConfig(measurement_sigma=0.2))
    raw = 3.0 + rng.normal(0.0, 0.2, 2000)
    out = np.array([filt.update(v) for v in raw])[500:]
    assert out.std() < 0.5 * raw.std()
    assert abs(out.mean() - 3.0) < 0.05


def test_axial_force_sign_convention() -> None:
    # The sensor reports minus the external load; a push along +axis reads as negative.
    axis = np.array([0.0, 0.0, 1.0])
    assert axial_contact_force([0.0, 0.0, -2.5], [0.0, 0.0, 0.0], axis) == 2.5


def test_the_tare_turns_with_the_hand_so_weight_is_not_read_as_contact() -> None:
    """A hand holding a 0.8 kg load (sensor reads minus the load) tilts 20 deg about x along a
    curved stroke: the fixed tare reads the weight's shift as ~2.7 N of contact; the turned
    tare reads none."""
    from scipy.spatial.transform import Rotation

    from drawbot.control.force import turned_tare

    g_world = np.array([0.0, 0.0, -9.81 * 0.8])
    axis_hand = np.array([0.0, 1.0, 0.0])  # the pen axis in the hand frame
    R0 = np.eye(3)
    R1 = Rotation.from_euler("x", 20, degrees=True).as_matrix()
    reading = lambda R: np.concatenate([-(R.T @ g_world), np.zeros(3)])  # noqa: E731
    tare = reading(R0)
    fixed = axial_contact_force(reading(R1), tare, axis_hand)
    turned = axial_contact_force(reading(R1), turned_tare(tare, R0, R1), axis_hand)
    assert abs(fixed) > 2.5
    assert abs(turned) < 1e-9


def test_the_steady_state_update_gives_the_full_kalman_estimate() -> None:
    """After the gain converges the filter switches to filterpy's steady-state update; the
    estimate must stay the full filter's, including across a reset and a force step."""
    from filterpy.kalman import KalmanFilter

    rng = np.random.default_rng(4)
    dt = 1.0 / 60.0
    filt = ForceFilter(dt, ForceFilterConfig(measurement_sigma=0.05))
    ref: KalmanFilter = ForceFilter(dt, ForceFilterConfig(measurement_sigma=0.05))._kf
    filt.reset(0.0)
    ref.x, ref.P = np.array([[0.0], [0.0]]), np.diag([0.01, 100.0])
    z = np.concatenate([np.zeros(50), np.full(300, 3.0)]) + rng.normal(0.0, 0.05, 350)
    out, full = [], []
    for v in z:
        out.append(filt.update(float(v)))
        ref.predict()
        ref.update(np.array([[v]]))
        full.append(float(ref.x[0, 0]))
    assert filt._steady  # the fast path really ran
    assert np.max(np.abs(np.array(out) - np.array(full))) < 1e-9
