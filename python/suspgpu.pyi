"""Batch evaluation of quarter-car and half-car suspension designs on random roads (SI units
throughout).

Every error is a ValueError with the message `suspgpu` prints on the command line.
"""

from os import PathLike
from typing import Literal, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Genes = Union[npt.ArrayLike, Sequence[float]]
_Path = Union[str, PathLike[str]]

class PerRoad:
    """Per-road metrics, arrays of shape (designs, speeds, roads)."""

    @property
    def J(self) -> npt.NDArray[np.float64]:
        """w1 J1 + w2 J2 of each road, N."""
    @property
    def J1(self) -> npt.NDArray[np.float64]:
        """RMS sprung-mass force, N."""
    @property
    def J2(self) -> npt.NDArray[np.float64]:
        """RMS dynamic tyre load, N."""
    @property
    def travel_rms(self) -> npt.NDArray[np.float64]:
        """RMS suspension travel, m."""
    @property
    def travel_peak(self) -> npt.NDArray[np.float64]:
        """Peak |suspension travel|, m."""
    @property
    def lift_off_fraction(self) -> npt.NDArray[np.float64]:
        """Fraction of time the dynamic tyre load exceeds the static wheel load."""
    @property
    def failed(self) -> npt.NDArray[np.bool_]:
        """Whether the trajectory failed (non-finite or out of physical bounds)."""

class Results:
    """Means over the roads, arrays of shape (designs, speeds)."""

    @property
    def J(self) -> npt.NDArray[np.float64]:
        """0.15 J1 + 0.85 J2 (the paper's weights), N."""
    @property
    def J1(self) -> npt.NDArray[np.float64]:
        """Mean RMS sprung-mass force, N."""
    @property
    def J2(self) -> npt.NDArray[np.float64]:
        """Mean RMS dynamic tyre load, N."""
    @property
    def J_stderr(self) -> npt.NDArray[np.float64]:
        """Standard error of J over the roads, N (0 in the frequency domain)."""
    @property
    def travel_rms(self) -> npt.NDArray[np.float64]:
        """Mean RMS suspension travel, m."""
    @property
    def travel_peak(self) -> npt.NDArray[np.float64]:
        """Largest |suspension travel| over the roads, m (in the frequency domain 3 × the RMS
        travel, the level the Gaussian travel exceeds 0.27 % of the time)."""
    @property
    def lift_off_fraction(self) -> npt.NDArray[np.float64]:
        """Mean fraction of time the tyre would leave the road."""
    @property
    def failed(self) -> npt.NDArray[np.int64]:
        """Failed roads per (design, speed), left out of the means."""
    @property
    def speeds(self) -> npt.NDArray[np.float64]:
        """Vehicle speeds, m/s."""
    @property
    def per_road(self) -> Optional[PerRoad]:
        """Per-road metrics (time domain); None in the frequency domain."""

class HalfCarPerRoad:
    """A half car's per-road metrics: arrays of shape (designs, speeds, roads); the per-axle ones
    (designs, speeds, roads, 2), front then rear."""

    @property
    def J(self) -> npt.NDArray[np.float64]:
        """w1 J1 + w2 J2 of each road, N."""
    @property
    def J1(self) -> npt.NDArray[np.float64]:
        """sqrt(½ Σ_i (m_i RMS(z̈_bi))²) over the axles, N (Wk-weighted under that comfort measure)."""
    @property
    def J2(self) -> npt.NDArray[np.float64]:
        """sqrt(½ Σ_i RMS(F_ti)²) over the axles, N."""
    @property
    def a_w(self) -> npt.NDArray[np.float64]:
        """ISO 2631-1 a_w at the seat, m/s²."""
    @property
    def heave_rms(self) -> npt.NDArray[np.float64]:
        """RMS heave acceleration of the centre of mass, m/s²."""
    @property
    def pitch_rms(self) -> npt.NDArray[np.float64]:
        """RMS pitch acceleration, rad/s²."""
    @property
    def body_force_rms(self) -> npt.NDArray[np.float64]:
        """Per axle m_i RMS(z̈_bi), N: the axle's J1 term."""
    @property
    def tyre_load_rms(self) -> npt.NDArray[np.float64]:
        """Per axle RMS dynamic tyre load, N: the axle's J2 term."""
    @property
    def travel_rms(self) -> npt.NDArray[np.float64]:
        """Per axle RMS suspension travel, m."""
    @property
    def travel_peak(self) -> npt.NDArray[np.float64]:
        """Per axle peak |suspension travel|, m."""
    @property
    def lift_off_fraction(self) -> npt.NDArray[np.float64]:
        """Per axle fraction of time the tyre load exceeds the corner's static wheel load."""
    @property
    def failed(self) -> npt.NDArray[np.bool_]:
        """Whether the trajectory failed."""

class HalfCarResults:
    """A half car's means over the roads: arrays of shape (designs, speeds); the per-axle ones
    (designs, speeds, 2), front then rear. The same numbers as `suspgpu eval --vehicle half-car
    --designs` (columns J_N, ..., travel_rms_front_m, travel_rms_rear_m, ...)."""

    @property
    def J(self) -> npt.NDArray[np.float64]: ...
    @property
    def J1(self) -> npt.NDArray[np.float64]: ...
    @property
    def J2(self) -> npt.NDArray[np.float64]: ...
    @property
    def J_stderr(self) -> npt.NDArray[np.float64]:
        """Standard error of J over the roads, N (0 in the frequency domain)."""
    @property
    def a_w(self) -> npt.NDArray[np.float64]:
        """Mean a_w at the seat, m/s²."""
    @property
    def heave_rms(self) -> npt.NDArray[np.float64]: ...
    @property
    def pitch_rms(self) -> npt.NDArray[np.float64]: ...
    @property
    def body_force_rms(self) -> npt.NDArray[np.float64]: ...
    @property
    def tyre_load_rms(self) -> npt.NDArray[np.float64]: ...
    @property
    def travel_rms(self) -> npt.NDArray[np.float64]: ...
    @property
    def travel_peak(self) -> npt.NDArray[np.float64]:
        """Per axle the largest |travel| over the roads, m (3 × the RMS in the frequency domain)."""
    @property
    def lift_off_fraction(self) -> npt.NDArray[np.float64]: ...
    @property
    def ride_frequency(self) -> npt.NDArray[np.float64]:
        """Ride frequency of each design's axles, Hz, shape (designs, 2)."""
    @property
    def failed(self) -> npt.NDArray[np.int64]: ...
    @property
    def speeds(self) -> npt.NDArray[np.float64]: ...
    @property
    def per_road(self) -> Optional[HalfCarPerRoad]:
        """Per-road metrics (time domain); None in the frequency domain."""

class Evaluator:
    """The time-domain evaluator of one scenario: roads prepared once, backend kept open.

    `vehicle` and `damper` take the names of the config file's [vehicle] and [damper] sections
    (SI units); `road_phases` and `road_profile` are CSV paths as on the command line. A setting
    left as None takes the command line's default (speeds 10:40 m/s, 8 roads of class A, paper
    PSD, seed 1, 100 m, exact-w at its default step, f32). `speeds` and the genes are 1-D arrays
    (or sequences) of numbers; anything else is a ValueError naming the shape given. The MR
    model's damping is the damper's: `vehicle={"damping": ...}` with it is a ValueError, as
    `--c` with `--model mr` is on the command line.
    """

    def __init__(
        self,
        model: Literal["mr", "linear"] = "mr",
        speeds: Optional[_Genes] = None,
        roads: Optional[int] = None,
        road_class: Optional[str] = None,
        psd: Optional[Literal["paper", "iso8608"]] = None,
        seed: Optional[int] = None,
        road_phases: Optional[_Path] = None,
        road_profile: Optional[_Path] = None,
        length: Optional[float] = None,
        vehicle: Union[Literal["quarter-car", "half-car"], Mapping[str, float], None] = None,
        damper: Optional[Mapping[str, float]] = None,
        integrator: Optional[Literal["exact-w", "rk4"]] = None,
        dt: Optional[float] = None,
        precision: Optional[Literal["f32", "f64"]] = None,
        backend: Literal["auto", "gpu", "cpu"] = "auto",
        adapter: Optional[str] = None,
        body_mass: Optional[float] = None,
        pitch_inertia: Optional[float] = None,
        front_distance: Optional[float] = None,
        rear_distance: Optional[float] = None,
        seat_offset: Optional[float] = None,
        front_unsprung_mass: Optional[float] = None,
        rear_unsprung_mass: Optional[float] = None,
        front_tyre_stiffness: Optional[float] = None,
        rear_tyre_stiffness: Optional[float] = None,
    ) -> None: ...
    def evaluate(
        self,
        ks: Optional[_Genes] = None,
        c: Optional[_Genes] = None,
        damper_scale: Optional[_Genes] = None,
        *,
        kf: Optional[_Genes] = None,
        kr: Optional[_Genes] = None,
        cf: Optional[_Genes] = None,
        cr: Optional[_Genes] = None,
        damper_scale_front: Optional[_Genes] = None,
        damper_scale_rear: Optional[_Genes] = None,
    ) -> Union[Results, HalfCarResults]:
        """Every design at every speed over every road, as one batch with the GIL released.
        The quarter car's designs are ks N/m, c N s/m, damper_scale (a Results); the half car's
        kf, kr N/m, cf, cr N s/m, damper_scale_front, damper_scale_rear (a HalfCarResults), the
        genes of the other kind a ValueError. A missing c (cf, cr) is the vehicle's damping, a
        missing scale 1; a gene the model does not read is a ValueError, as its column is in
        `eval --designs`. A design whose every road fails at a speed is a ValueError naming it
        and the speed."""
    @property
    def vehicle(self) -> Literal["quarter-car", "half-car"]: ...
    @property
    def backend(self) -> Literal["cpu", "gpu"]: ...
    @property
    def device(self) -> str: ...
    @property
    def backend_line(self) -> str:
        """Which backend runs and why."""
    @property
    def roads(self) -> int: ...
    @property
    def speeds(self) -> npt.NDArray[np.float64]: ...

def frequency_domain(
    ks: Optional[_Genes] = None,
    c: Optional[_Genes] = None,
    speeds: Optional[_Genes] = None,
    road_class: Optional[str] = None,
    psd: Optional[Literal["paper", "iso8608"]] = None,
    vehicle: Union[Literal["quarter-car", "half-car"], Mapping[str, float], None] = None,
    form: Literal["continuous", "discrete"] = "continuous",
    *,
    kf: Optional[_Genes] = None,
    kr: Optional[_Genes] = None,
    cf: Optional[_Genes] = None,
    cr: Optional[_Genes] = None,
    body_mass: Optional[float] = None,
    pitch_inertia: Optional[float] = None,
    front_distance: Optional[float] = None,
    rear_distance: Optional[float] = None,
    seat_offset: Optional[float] = None,
    front_unsprung_mass: Optional[float] = None,
    rear_unsprung_mass: Optional[float] = None,
    front_tyre_stiffness: Optional[float] = None,
    rear_tyre_stiffness: Optional[float] = None,
) -> Union[Results, HalfCarResults]:
    """The linear model from the road PSD (no roads, no backend); per_road is None. With
    vehicle="half-car" the half car's (exact with the wheelbase delay), designs kf, kr, cf, cr,
    as `eval --vehicle half-car --model linear --designs`."""

def road(
    speed: float,
    realisation: int = 0,
    roads: Optional[int] = None,
    road_class: Optional[str] = None,
    psd: Optional[Literal["paper", "iso8608"]] = None,
    seed: Optional[int] = None,
    road_phases: Optional[_Path] = None,
    road_profile: Optional[_Path] = None,
    length: Optional[float] = None,
    integrator: Optional[Literal["exact-w", "rk4"]] = None,
    dt: Optional[float] = None,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """One realisation at one speed as `suspgpu road` writes it: time s, distance m, height m."""
