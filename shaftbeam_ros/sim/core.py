# Copyright 2026 shaftbeam_ros contributors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The simulated rig without ROS: fixed-step exact integration, commands, watchdog, outputs.

:class:`Simulator` is what ``sim_node`` steps.  Time is an integer count of physics steps,
so sim time ``steps / physics_rate_hz`` never drifts.  Each physics step is the exact
zero-order-hold solution of the linear model over ``1 / physics_rate_hz`` seconds; a control
period is ``steps_per_period`` physics steps with the command held.  The outputs published
as ``joint_states`` are computed in SI by one matrix-vector product (see
:data:`JOINT_NAMES`, :data:`EFFORT_MEANING`).

Commands (SI): the servo reference theta_ref [rad] in position mode, the motor torque [N m]
in torque mode, the armature voltage [V] in voltage mode (``dc_motor.MotorStepper`` drives
the torque-input model).  A non-finite command is rejected; one beyond its limit
(``position_limit`` [rad] for theta_ref, ``torque_limit`` [N m] for the torque, the motor's
``voltage_limit`` [V]) is clamped (``limit_policy='clamp'``, counted as 'clamped') or
rejected (``'reject'``, counted as 'out_of_range').  The watchdog runs on sim time: when no
command arrived for ``command_timeout`` seconds the position mode holds its last reference
and the torque and voltage modes drop their command to zero, both reported, until the next
accepted command.

Hardware options, all off by default and chosen once when a :class:`ModelCore` is built
(the default configuration keeps its one-product-per-step loop): centrifugal stiffening
(``stiffening.StiffenedStepper``), the DC motor (voltage mode), and sensor models applied
to the *published* outputs only (:attr:`Simulator.y`; the state and :attr:`Simulator.y_true`
are untouched): encoders on the motor and disk angles, strain-gauge noise and bias on the
root moment and shear, and a latency of N physics steps on the whole published sample.
"""

import copy
from dataclasses import dataclass, field, replace
import importlib
import math

import numpy as np

from .integrate import IntegrationError, zoh_discretize
from .._validate import choice, number
from ..interface import EFFORT_MEANING, JOINT_NAMES  # noqa: F401 - re-exported
from ..physics import paper_model as model_module
from ..physics.dc_motor import DCMotorParams, MotorStepper
from ..physics.paper_model import ShaftBeamModel
from ..physics.params import NondimParams, ServoParams
from ..physics.sensors import Encoder, Latency, StrainGauge
from ..physics.stiffening import StiffenedStepper

NS_PER_S = 1_000_000_000

#: Rows of :attr:`Simulator.y` (SI): the 12 joint_states values, then the extras.
OUTPUT_ROWS = (
    'theta_m', 'theta_d', 'psi', 'tip',                     # positions [rad, rad, rad, m]
    'theta_m_dot', 'theta_d_dot', 'psi_dot', 'tip_dot',     # velocities
    'motor_torque', 'root_moment', 'shaft_torque', 'root_shear',   # efforts
    'theta_m_ddot', 'theta_d_ddot',                         # extras [rad/s^2]
)

COMMAND_MODES = ('position', 'torque', 'voltage')
LIMIT_POLICIES = ('clamp', 'reject')
ROOT_LOAD_MODELS = ('modal', 'inertial')
ENCODER_MODES = ('floor', 'round')

#: SimConfig fields that a runtime change (Simulator.prepare) cannot touch.
FIXED_WHILE_RUNNING = (
    'physics_rate_hz', 'command_mode', 'centrifugal_stiffening',
    'sensor_encoder_counts_per_rev', 'sensor_encoder_mode', 'sensor_moment_noise_std',
    'sensor_moment_bias', 'sensor_shear_noise_std', 'sensor_shear_bias', 'sensor_seed',
    'sensor_latency_steps')

#: Reasons a command is counted in :attr:`Simulator.command_counts`.
COMMAND_COUNT_KEYS = ('accepted', 'clamped', 'out_of_range', 'non_finite')


@dataclass(frozen=True)
class SimConfig:
    """
    Everything the simulator needs, validated.

    Attributes
    ----------
    params : NondimParams
        Model parameters and their SI scales.
    servo_omega_c : float
        Servo closed-loop natural frequency omega_c [rad/s] (position mode).
    servo_zeta_c : float
        Servo damping ratio [-].
    physics_rate_hz : int
        Physics steps per second [Hz].
    steps_per_period : int
        Physics steps per control period (physics_rate_hz / publish_rate_hz) [-].
    command_mode : {'position', 'torque', 'voltage'}
        What the command is: theta_ref [rad], motor torque [N m] or armature voltage [V].
    position_limit : float
        |theta_ref| limit in position mode; |theta_m| limit in torque mode, beyond which the
        drive is cut (fault 'angle_limit') [rad].
    torque_limit : float
        |torque| command limit in torque mode; in position mode only reported [N m].
    limit_policy : {'clamp', 'reject'}
        What an out-of-range command does.
    command_timeout : float
        Watchdog timeout in sim time [s]; 0 disables it.
    initial_theta_m, initial_q_s, initial_q_b : float
        Initial motor angle [rad], shaft and beam modal coordinates [-] (q_b = tip / l_b).
    root_load_model : {'modal', 'inertial'}
        Root loads from the mode (strain gauge) or from the d'Alembert resultant.
    shaft_modes, beam_modes : int
        Number of modes (1 and 1 for the paper's model).
    model_basis : str
        'paper' (eq. 32) or a basis offered by ``shaftbeam_ros.physics.multimode``.
    centrifugal_stiffening : bool
        Integrate with ``stiffening.StiffenedStepper`` (paper model, position or torque
        mode only).
    motor : DCMotorParams or None
        DC motor, gearbox and amplifier of voltage mode (default ``DCMotorParams()``);
        None in the other modes.
    sensor_encoder_counts_per_rev : int
        Encoder counts per revolution on the published motor and disk angles; 0 = off.
    sensor_encoder_mode : {'floor', 'round'}
        Encoder quantisation rule.
    sensor_moment_noise_std, sensor_moment_bias : float
        Strain-gauge noise standard deviation and bias on the published M_z [N m].
    sensor_shear_noise_std, sensor_shear_bias : float
        The same on the published F_y [N].
    sensor_seed : int
        Noise seed (moment: seed, shear: seed + 1).
    sensor_latency_steps : int
        Delay of the whole published sample [physics steps]; 0 = off.

    """

    params: NondimParams = field(default_factory=NondimParams)
    servo_omega_c: float = 0.06
    servo_zeta_c: float = 0.7
    physics_rate_hz: int = 1000
    steps_per_period: int = 1
    command_mode: str = 'position'
    position_limit: float = 2.0 * math.pi
    torque_limit: float = 10.0
    limit_policy: str = 'clamp'
    command_timeout: float = 0.5
    initial_theta_m: float = 0.0
    initial_q_s: float = 0.0
    initial_q_b: float = 0.0
    root_load_model: str = 'modal'
    shaft_modes: int = 1
    beam_modes: int = 1
    model_basis: str = 'paper'
    centrifugal_stiffening: bool = False
    motor: DCMotorParams = None
    sensor_encoder_counts_per_rev: int = 0
    sensor_encoder_mode: str = 'floor'
    sensor_moment_noise_std: float = 0.0
    sensor_moment_bias: float = 0.0
    sensor_shear_noise_std: float = 0.0
    sensor_shear_bias: float = 0.0
    sensor_seed: int = 0
    sensor_latency_steps: int = 0

    def __post_init__(self):
        """Validate every field."""
        if not isinstance(self.params, NondimParams):
            raise TypeError(f'params must be NondimParams, got {type(self.params).__name__}')
        s = object.__setattr__
        s(self, 'servo_omega_c', number('servo_omega_c', self.servo_omega_c, 'rad/s', lo=0.0,
                                        lo_open=True))
        s(self, 'servo_zeta_c', number('servo_zeta_c', self.servo_zeta_c, '[-]', lo=0.0,
                                       lo_open=True, hi=10.0))
        s(self, 'physics_rate_hz', number('physics_rate_hz', self.physics_rate_hz, 'Hz', lo=1,
                                          hi=1_000_000, integer=True))
        s(self, 'steps_per_period', number('steps_per_period', self.steps_per_period, '[-]',
                                           lo=1, hi=1_000_000, integer=True))
        choice('command_mode', self.command_mode, COMMAND_MODES)
        s(self, 'position_limit', number('position_limit', self.position_limit, 'rad', lo=0.0,
                                         lo_open=True))
        s(self, 'torque_limit', number('torque_limit', self.torque_limit, 'N m', lo=0.0,
                                       lo_open=True))
        choice('limit_policy', self.limit_policy, LIMIT_POLICIES)
        s(self, 'command_timeout', number('command_timeout', self.command_timeout, 's', lo=0.0))
        for name in ('initial_theta_m', 'initial_q_s', 'initial_q_b'):
            s(self, name, number(name, getattr(self, name), '[-]'))
        if abs(self.initial_theta_m) > self.position_limit:
            raise ValueError(f'initial_theta_m = {self.initial_theta_m:g} rad is beyond '
                             f'position_limit = {self.position_limit:g} rad')
        choice('root_load_model', self.root_load_model, ROOT_LOAD_MODELS)
        s(self, 'shaft_modes', number('shaft_modes', self.shaft_modes, '[-]', lo=1, hi=50,
                                      integer=True))
        s(self, 'beam_modes', number('beam_modes', self.beam_modes, '[-]', lo=1, hi=50,
                                     integer=True))
        if not isinstance(self.model_basis, str) or not self.model_basis:
            raise ValueError(f'model_basis must be a non-empty string, got {self.model_basis!r}')
        self._check_hardware()

    def _check_hardware(self):
        """Validate the motor, stiffening and sensor fields and their combinations."""
        s = object.__setattr__
        if self.command_mode == 'voltage':
            if self.motor is None:
                s(self, 'motor', DCMotorParams())
            if not isinstance(self.motor, DCMotorParams):
                raise TypeError(f'motor must be DCMotorParams, got {type(self.motor).__name__}')
        else:
            s(self, 'motor', None)
        if not isinstance(self.centrifugal_stiffening, bool):
            raise ValueError('centrifugal_stiffening must be true or false, got '
                             f'{self.centrifugal_stiffening!r}')
        if self.centrifugal_stiffening:
            if self.command_mode == 'voltage':
                raise ValueError(
                    'centrifugal_stiffening is not available with command_mode voltage '
                    '(StiffenedStepper integrates the torque-input model, not the motor '
                    'model with its back-EMF and current limit): use torque or position mode')
            if (self.shaft_modes, self.beam_modes, self.model_basis) != (1, 1, 'paper'):
                raise ValueError(
                    'centrifugal_stiffening needs the paper model (shaft_modes = beam_modes '
                    "= 1, model_basis 'paper'): StiffenedStepper knows the stiffness of the "
                    f'one beam mode of eq. (32) only, got {self.shaft_modes} + '
                    f'{self.beam_modes} modes, basis {self.model_basis!r}')
        for name, hi in (('sensor_encoder_counts_per_rev', 1e9), ('sensor_seed', 2 ** 31 - 1),
                         ('sensor_latency_steps', 1e5)):
            s(self, name, number(name, getattr(self, name), '[-]', lo=0, hi=hi, integer=True))
        choice('sensor_encoder_mode', self.sensor_encoder_mode, ENCODER_MODES)
        for name, unit in (('sensor_moment_noise_std', 'N m'), ('sensor_shear_noise_std', 'N')):
            s(self, name, number(name, getattr(self, name), unit, lo=0.0))
        for name, unit in (('sensor_moment_bias', 'N m'), ('sensor_shear_bias', 'N')):
            s(self, name, number(name, getattr(self, name), unit))

    @property
    def sensors_enabled(self):
        """Return True when any sensor model changes the published outputs."""
        return bool(self.sensor_encoder_counts_per_rev or self.sensor_moment_noise_std
                    or self.sensor_moment_bias or self.sensor_shear_noise_std
                    or self.sensor_shear_bias or self.sensor_latency_steps)

    @property
    def command_limit(self):
        """Limit of |command|: position_limit [rad], torque_limit [N m] or voltage_limit [V]."""
        if self.command_mode == 'position':
            return self.position_limit
        if self.command_mode == 'torque':
            return self.torque_limit
        return self.motor.voltage_limit

    @property
    def publish_rate_hz(self):
        """Control (publish) rate physics_rate_hz / steps_per_period [Hz]."""
        return self.physics_rate_hz / self.steps_per_period

    @property
    def servo(self):
        """Return the servo as :class:`ServoParams` (omega_c / Omega)."""
        return ServoParams.from_si(self.servo_omega_c, self.servo_zeta_c,
                                   self.params.omega_ref)

    def replace(self, **changes):
        """Return a validated copy with some fields changed."""
        return replace(self, **changes)


def build_model(params, servo, input_mode, shaft_modes=1, beam_modes=1, basis='paper'):
    """
    Build the model the simulator integrates.

    The paper's eq. (32) (:class:`ShaftBeamModel`) for one shaft and one beam mode in the
    'paper' basis; anything else is delegated to ``shaftbeam_ros.physics.multimode.MultiModeModel``
    (same interface: A, B, coordinates, n_states, output_matrices(), output_scales(),
    state_from(); its output row names in ``output_names``) when that module exists.

    Parameters
    ----------
    params : NondimParams
        Model parameters.
    servo : ServoParams
        Servo loop (position mode).
    input_mode : {'position', 'torque'}
        Input form.
    shaft_modes, beam_modes : int
        Numbers of modes.
    basis : str
        Mode basis name.

    Returns
    -------
    object
        The model.

    Raises
    ------
    ValueError
        If the combination is not available, with the reason.

    """
    if (shaft_modes, beam_modes, basis) == (1, 1, 'paper'):
        return ShaftBeamModel(params, servo, input_mode)
    try:
        multimode = importlib.import_module('shaftbeam_ros.physics.multimode')
    except ImportError:
        raise ValueError(
            f'shaft_modes = {shaft_modes}, beam_modes = {beam_modes}, model_basis = '
            f'{basis!r} need shaftbeam_ros.physics.multimode, which is not available: only the '
            "paper's model (1, 1, 'paper') can be used") from None
    try:
        return multimode.MultiModeModel(params, servo, input_mode, shaft_modes=shaft_modes,
                                        beam_modes=beam_modes, basis=basis)
    except TypeError as exc:
        raise ValueError(f'shaftbeam_ros.physics.multimode.MultiModeModel rejected the options: '
                         f'{exc}') from None


def _output_names(model):
    names = getattr(model, 'output_names', None)
    return tuple(names) if names is not None else model_module.OUTPUT_NAMES


def _shaft_torque_row(model, rows):
    """Nondimensional (C row, D) of the shaft torque on the disk, over J_T Omega^2."""
    if 'shaft_torque' in rows:
        return rows['shaft_torque']
    if isinstance(model, ShaftBeamModel):
        # psi row of eq. (32) in psi form: theta_d'' + mu_b I1 q_b'' = -(k psi + c psi'),
        # i.e. the torque the shaft applies to the disk assembly (J_T lumping of the paper).
        c1 = model.params.mu_b * model.I1
        (ct, dt), (cb, db) = rows['theta_d_ddot'], rows['q_b_ddot']
        return ct + c1 * cb, dt + c1 * db
    raise ValueError(f'{type(model).__name__} has no shaft_torque output')


def beam_shape_matrix(model, xi):
    """
    Matrix mapping the state to the beam deflection / l_b at the points xi [-].

    Parameters
    ----------
    model : object
        The model (:class:`ShaftBeamModel`, or one with ``beam_deflection_matrix(xi)``).
    xi : array_like
        Positions along the beam x / l_b in [0, 1].

    Returns
    -------
    numpy.ndarray
        Shape (len(xi), n_states).

    """
    xi = np.asarray(xi, dtype=float)
    if hasattr(model, 'beam_deflection_matrix'):
        return np.asarray(model.beam_deflection_matrix(xi), dtype=float)
    out = np.zeros((xi.size, model.n_states))
    out[:, list(model.coordinates).index('q_b')] = model.beam(xi)
    return out


class ModelCore:
    """
    The precomputed, immutable part of a simulator: model, exact step, output map.

    Built off to the side and swapped in whole, so a parameter change is atomic.

    Parameters
    ----------
    config : SimConfig
        Validated configuration.

    Raises
    ------
    ValueError
        If the model cannot be built (the message says why).

    """

    def __init__(self, config):
        try:
            self._build(config)
        except (ArithmeticError, ValueError) as exc:
            # a numerical failure deep in the model (a modal root not found, a division by
            # an underflowed mode value, a singular matrix) is a refusal of the parameters,
            # not a crash: say which set could not be built
            if isinstance(exc, ValueError) and not isinstance(exc, np.linalg.LinAlgError) \
                    and 'f(a) and f(b)' not in str(exc):
                raise
            p = config.params
            raise ValueError(
                f'the model cannot be built with K = {p.K:g}, mu_b = {p.mu_b:g}, mu_s = '
                f'{p.mu_s:g}, r_ratio = {p.r_ratio:g}, jm_ratio = {p.jm_ratio:g} (too '
                f'extreme: {type(exc).__name__}: {exc})') from None

    def _build(self, config):
        self.config = config
        p = config.params
        mode = config.command_mode
        self.model = build_model(p, config.servo, 'position' if mode == 'position' else
                                 'torque', config.shaft_modes, config.beam_modes,
                                 config.model_basis)
        m = self.model
        self.dtau = p.omega_ref / config.physics_rate_hz
        self.torque_scale = p.inertia_ref * p.omega_ref ** 2      # N m per model unit
        names = _output_names(m)
        c, d = m.output_matrices()
        #: 'lti' (x+ = step_matrix @ [x; u]), 'stiffened' or 'motor' (stepper.step)
        self.kind, self.stepper, self.output_matrix_held = 'lti', None, None
        if mode == 'voltage':
            self.kind = 'motor'
            self.stepper = MotorStepper(m, config.motor, self.dtau)
            vm = self.stepper.vm
            mats = (self.stepper.Ad, self.stepper.Ad_held)
            c_v, d_v = vm.output_matrices()
            if vm.inductive:
                # the current is a state: a saturated step sets it to the limit, same map
                c_h, d_h = c_v, d_v
            else:
                # saturated step: current held at the limit, friction only (input: amperes)
                c_w = np.zeros((1, m.n_states))
                c_w[0, vm.speed_index] = 1.0
                c_h, d_h = c + vm.k_friction * (d @ c_w), d * vm.k_amp
            self.output_matrix_held = self._si_outputs(m, names, c_h, d_h)
            c, d = c_v, d_v
            self.n = vm.n_states
            self.input_gain = 1.0                  # volts
        else:
            if config.centrifugal_stiffening:
                self.kind = 'stiffened'
                self.stepper = StiffenedStepper(m, self.dtau)
                mats = (self.stepper.Ad,)
            self.n = m.n_states
            self.input_gain = 1.0 if mode == 'position' else 1.0 / self.torque_scale
        n = self.n
        ad, bd = zoh_discretize(m.A, m.B, self.dtau)
        if self.kind == 'lti':
            mats = (ad, bd)
        if not all(np.isfinite(a).all() for a in mats):
            raise ValueError('the discretised model is not finite (parameters too extreme '
                             'for this physics_rate_hz)')
        #: [Ad | Bd]: x+ = step_matrix @ [x; u] (the mechanical model; used when kind 'lti')
        self.step_matrix = np.ascontiguousarray(np.hstack([ad, bd]))
        # y = output_matrix @ [x; u_model], SI
        self.output_matrix = self._si_outputs(m, names, c, d)
        x0 = m.state_from(theta_m=config.initial_theta_m, q_s=config.initial_q_s,
                          q_b=config.initial_q_b)
        self.initial_state = np.concatenate([x0, np.zeros(n - x0.size)])
        self.coordinates = tuple(m.coordinates)
        om, lb = p.omega_ref, p.beam_length
        # every beam coordinate (q_b, or q_b1, q_b2, ... of a multimode model) is a tip
        # deflection over l_b; angles are rad; extra states (motor current [A]) stay as they are
        coord_scale = np.array([lb if c.startswith('q_b') else 1.0 for c in self.coordinates])
        #: multipliers state -> SI (rad, m, rad/s, m/s, A) for carrying a state across a swap
        self.si_scale = np.concatenate([coord_scale, coord_scale * om,
                                        np.ones(n - 2 * coord_scale.size)])

    def _si_outputs(self, m, names, c, d):
        """SI output map (rows OUTPUT_ROWS) of y = C x + D u, as a (rows, n + 1) matrix."""
        scales = np.asarray(m.output_scales(), dtype=float)
        rows = {nm: (c[i] * scales[i], d[i, 0] * scales[i]) for i, nm in enumerate(names)}
        ts = self.torque_scale
        st = _shaft_torque_row(m, {nm: (c[i], d[i, 0]) for i, nm in enumerate(names)})
        rows['shaft_torque'] = (st[0] * ts, st[1] * ts)
        suffix = '' if self.config.root_load_model == 'modal' else '_inertial'
        pick = {
            'theta_m': 'theta_m', 'theta_d': 'theta_d', 'psi': 'psi', 'tip': 'q_b',
            'theta_m_dot': 'theta_m_dot', 'theta_d_dot': 'theta_d_dot', 'psi_dot': 'psi_dot',
            'tip_dot': 'q_b_dot', 'motor_torque': 'motor_torque',
            'root_moment': 'root_moment' + suffix, 'shaft_torque': 'shaft_torque',
            'root_shear': 'root_shear' + suffix, 'theta_m_ddot': 'theta_m_ddot',
            'theta_d_ddot': 'theta_d_ddot',
        }
        n = c.shape[1]
        out = np.empty((len(OUTPUT_ROWS), n + 1))
        for i, key in enumerate(OUTPUT_ROWS):
            cr, dr = rows[pick[key]]
            out[i, :n] = cr
            out[i, n] = dr
        if not np.isfinite(out).all():
            raise ValueError('the output map is not finite')
        return out

    def natural_frequencies_hz(self):
        """Undamped elastic natural frequencies with the motor held [Hz]."""
        f = getattr(self.model, 'natural_frequencies', None)
        if f is None:
            return np.array([])
        return np.asarray(f()) * self.config.params.omega_ref / (2.0 * math.pi)

    def map_state(self, x, old):
        """
        Carry a state of another core into this one, coordinate by coordinate in SI.

        Coordinates that this model does not have are dropped; new ones start at 0.

        Parameters
        ----------
        x : numpy.ndarray
            State of ``old``.
        old : ModelCore
            The core the state belongs to.

        Returns
        -------
        numpy.ndarray
            State of this core.

        """
        si = np.asarray(x, dtype=float) * old.si_scale
        k_old, k_new = len(old.coordinates), len(self.coordinates)
        out = np.zeros(self.n)
        for j, c in enumerate(self.coordinates):
            if c in old.coordinates:
                i = old.coordinates.index(c)
                out[j] = si[i]
                out[k_new + j] = si[k_old + i]
        # extra states after the coordinates and rates (the motor current [A]) carry over
        extra = min(old.n - 2 * k_old, self.n - 2 * k_new)
        out[2 * k_new:2 * k_new + extra] = si[2 * k_old:2 * k_old + extra]
        return out / self.si_scale


class Simulator:
    """
    The rig: state, held command, integer sim time, watchdog, faults and SI outputs.

    Not thread-safe: the node calls it under one lock.

    Parameters
    ----------
    config : SimConfig
        Validated configuration.

    Attributes
    ----------
    steps : int
        Physics steps since the last reset.
    y_true : numpy.ndarray
        SI outputs of the model at the current instant, rows :data:`OUTPUT_ROWS` (updated
        by every step; the command-dependent rows are left limits: the command held over
        the step that ended now).
    y : numpy.ndarray
        What is published: :attr:`y_true` itself when the sensor models are off, else the
        measured sample (encoders on theta_m, theta_d and so the twist, strain gauges on
        the root moment and shear, all of it delayed by ``sensor_latency_steps``).
    command_counts : dict
        Commands by outcome: 'accepted', 'clamped', 'out_of_range', 'non_finite'.
    current_limited_steps : int
        Physics steps taken with the motor current held at current_limit (voltage mode).
    fault : str
        '' or the latched fault: 'non_finite_state', 'angle_limit'.

    """

    def __init__(self, config):
        self.core = ModelCore(config)
        self.command_counts = dict.fromkeys(COMMAND_COUNT_KEYS, 0)
        self.torque_limit_exceeded = 0
        self.current_limited_steps = 0
        self.watchdog_trips = 0
        self.reconfigurations = 0
        self.y_true = np.zeros(len(OUTPUT_ROWS))
        self._y_good = np.zeros(len(OUTPUT_ROWS))
        self._build_sensors(config)
        self._xu = np.zeros(self.core.n + 1)
        self._bind()
        self.reset()

    def _build_sensors(self, c):
        """Build the sensor models of the configuration (None where off)."""
        self._sensors = c.sensors_enabled
        enc = Encoder(c.sensor_encoder_counts_per_rev, c.sensor_encoder_mode)
        moment = StrainGauge(c.sensor_moment_noise_std, c.sensor_moment_bias, c.sensor_seed,
                             'N m')
        shear = StrainGauge(c.sensor_shear_noise_std, c.sensor_shear_bias,
                            c.sensor_seed + 1, 'N')
        delay = Latency(c.sensor_latency_steps)
        self._encoder = enc if enc.enabled else None
        self._moment_gauge = moment if moment.enabled else None
        self._shear_gauge = shear if shear.enabled else None
        self._latency = delay if delay.enabled else None
        self.y = np.zeros(len(OUTPUT_ROWS)) if self._sensors else self.y_true

    def _bind(self):
        """Choose the stepping path once per core (the default one is a bare product loop)."""
        core = self.core
        self._tmp = np.zeros(core.n)
        self._xu_good = self._xu.copy()        # the last finite state (restored on a fault)
        self._xi = np.zeros(core.n + 1)        # [x; held current] for saturated motor steps
        self._held_current = None
        self._fast = core.kind == 'lti' and not self._sensors

    # ---------------------------------------------------------------- properties
    @property
    def config(self):
        """Return the active :class:`SimConfig`."""
        return self.core.config

    @property
    def model(self):
        """Return the active model."""
        return self.core.model

    @property
    def x(self):
        """Return a copy of the state (nondimensional, model coordinates; always finite)."""
        return self._xu[:self.core.n].copy()

    @property
    def sim_time_ns(self):
        """Sim time steps * 1e9 // physics_rate_hz [ns] (exact integer arithmetic)."""
        return self.steps * NS_PER_S // self.core.config.physics_rate_hz

    @property
    def sim_time(self):
        """Sim time [s]."""
        return self.steps / self.core.config.physics_rate_hz

    @property
    def command(self):
        """Return the command held now (SI: rad, N m or V), after watchdog and faults."""
        return self._u_si

    @property
    def watchdog_state(self):
        """
        Watchdog: 'waiting' (no command yet), 'ok', 'tripped', 'holding' or 'off'.

        'holding': timed out in position mode, where the last reference is held (the normal
        hold, not a fault); 'tripped': timed out in torque / voltage mode (drive at 0);
        'off': timeout 0.
        """
        c = self.core.config
        if c.command_timeout == 0.0:
            return 'off'
        if self._last_cmd_step is None:
            return 'waiting'
        if not self._tripped:
            return 'ok'
        return 'holding' if c.command_mode == 'position' else 'tripped'

    def command_age(self):
        """Sim time since the last accepted command [s] (inf before the first)."""
        if self._last_cmd_step is None:
            return math.inf
        return (self.steps - self._last_cmd_step) / self.core.config.physics_rate_hz

    # ------------------------------------------------------------------ control
    def reset(self):
        """
        Go back to the initial state at sim time 0; clear command, watchdog and fault.

        The sensor models restart too (noise re-seeded, latency FIFO emptied), so a run
        after a reset repeats the first one bit for bit.
        """
        self.steps = 0
        self._xu[:self.core.n] = self.core.initial_state
        self._last_cmd_step = None
        self._tripped = False
        self._held_current = None
        self.fault = ''
        c = self.core.config
        self._u_si = c.initial_theta_m if c.command_mode == 'position' else 0.0
        self._xu[self.core.n] = self._u_si * self.core.input_gain
        self._xu_good[:] = self._xu
        for sensor in (self._moment_gauge, self._shear_gauge, self._latency):
            if sensor is not None:
                sensor.reset()
        self._update_outputs()

    def check_command(self, value):
        """
        Validate a command against the mode's limit and count the outcome.

        Parameters
        ----------
        value : float
            theta_ref [rad] (position mode), motor torque [N m] (torque mode) or armature
            voltage [V] (voltage mode).

        Returns
        -------
        tuple
            (accepted, value, reason): the value to hold (clamped if so), reason '' or
            'clamped' (accepted), 'out_of_range' or 'non_finite' (rejected).

        """
        c = self.core.config
        try:
            v = float(value)
        except (TypeError, ValueError, OverflowError):    # 10**400 overflows a float
            v = math.nan
        if not math.isfinite(v):
            self.command_counts['non_finite'] += 1
            return False, v, 'non_finite'
        limit = c.command_limit
        reason = ''
        if abs(v) > limit:
            if c.limit_policy == 'reject':
                self.command_counts['out_of_range'] += 1
                return False, v, 'out_of_range'
            v = math.copysign(limit, v)
            self.command_counts['clamped'] += 1
            reason = 'clamped'
        self.command_counts['accepted'] += 1
        return True, v, reason

    def hold(self, value):
        """
        Hold an already checked command from the next step on; re-arm the watchdog.

        In torque and voltage mode a latched fault keeps the command at zero.

        Parameters
        ----------
        value : float
            Command in SI (rad, N m or V).

        """
        self._last_cmd_step = self.steps
        self._tripped = False
        if self.core.config.command_mode != 'position' and self.fault:
            value = 0.0
        self._u_si = value
        self._xu[self.core.n] = value * self.core.input_gain

    def set_command(self, value):
        """
        Check a command (:meth:`check_command`) and hold it if accepted.

        Parameters
        ----------
        value : float
            theta_ref [rad] (position mode), motor torque [N m] (torque mode) or armature
            voltage [V] (voltage mode).

        Returns
        -------
        tuple
            (accepted, reason).

        """
        ok, v, reason = self.check_command(value)
        if ok:
            self.hold(v)
        return ok, reason

    def _watchdog(self):
        c = self.core.config
        if (self._tripped or c.command_timeout == 0.0 or self._last_cmd_step is None
                or self.steps - self._last_cmd_step < c.command_timeout * c.physics_rate_hz):
            return
        self._tripped = True
        self.watchdog_trips += 1
        if c.command_mode != 'position':
            self._u_si = 0.0
            self._xu[self.core.n] = 0.0

    def step(self, n=1):
        """
        Advance n exact physics steps with the held command; return the published outputs.

        The watchdog is checked once before the steps.  A non-finite state restores the
        last finite one and latches the fault 'non_finite_state' (time goes on, the state
        stays); in torque and voltage mode |theta_m| > position_limit cuts the drive
        ('angle_limit').

        Parameters
        ----------
        n : int
            Number of physics steps, >= 0.

        Returns
        -------
        numpy.ndarray
            :attr:`y` (a view; copy it to keep it).

        """
        self._watchdog()
        xu, nx = self._xu, self.core.n
        if self.fault == 'non_finite_state':
            self.steps += n
            return self.y
        saved = xu.copy()
        start = self.steps
        if self._fast:
            tmp, mat, dot = self._tmp, self.core.step_matrix, np.dot
            for _ in range(n):
                dot(mat, xu, out=tmp)
                xu[:nx] = tmp
            self.steps += n
            ok = math.isfinite(xu.sum())
        else:
            ok = self._steps_general(n)
            self.steps = start + n
        if not ok:
            # back to the last finite state (``saved`` itself is not finite when the state
            # was corrupted from outside, e.g. by a fault-injection test)
            xu[:] = saved if math.isfinite(saved.sum()) else self._xu_good
            self._held_current = None
            self.fault = 'non_finite_state'
        self._update_outputs(measured=ok and self._sensors)
        return self.y

    def _steps_general(self, n):
        """Advance n steps with a stepper and/or the sensors; return False if non-finite."""
        core, xu, nx = self.core, self._xu, self.core.n
        kind, stepper, mat, tmp = core.kind, core.stepper, core.step_matrix, self._tmp
        sensors = self._sensors
        try:
            for _ in range(n):
                if kind == 'lti':
                    np.dot(mat, xu, out=tmp)
                    xu[:nx] = tmp
                elif kind == 'motor':
                    xn, info = stepper.step(xu[:nx], xu[nx])
                    xu[:nx] = xn
                    if info['current_saturated']:
                        self._held_current = info['current']
                        self.current_limited_steps += 1
                    else:
                        self._held_current = None
                else:
                    xu[:nx] = stepper.step(xu[:nx], xu[nx])
                if sensors:
                    self.steps += 1
                    if not self._compute_outputs():
                        return False
                    self._measure()
        except IntegrationError:
            return False
        return math.isfinite(xu.sum())

    def advance_period(self):
        """Advance one control period (steps_per_period physics steps); return :attr:`y`."""
        return self.step(self.core.config.steps_per_period)

    def _compute_outputs(self):
        """Update :attr:`y_true` from the state; False (last finite outputs kept) if not finite."""
        y = self.y_true
        if self._held_current is None:
            np.dot(self.core.output_matrix, self._xu, out=y)
        else:
            xi, n = self._xi, self.core.n
            xi[:n] = self._xu[:n]
            xi[n] = self._held_current
            np.dot(self.core.output_matrix_held, xi, out=y)
        if not math.isfinite(y.sum()):
            # keep publishing the last finite outputs; the state is frozen from now on
            y[:] = self._y_good
            self.fault = 'non_finite_state'
            return False
        # publish the twist as the difference of the published angles, so that
        # theta_d - theta_m == shaft_twist holds exactly in floating point
        y[1] = y[0] + y[2]
        y[2] = y[1] - y[0]
        y[5] = y[4] + y[6]
        y[6] = y[5] - y[4]
        if self.core.config.command_mode == 'torque':
            y[8] = self._u_si          # the motor torque is the command, exactly
        self._y_good[:] = y
        return True

    def _measure(self):
        """Sample the sensors on :attr:`y_true` (one physics step) into :attr:`y`."""
        m = self.y_true.copy()
        enc = self._encoder
        if enc is not None:
            # both angles are read by encoders; the twist is their difference (exactly)
            m[0] = enc(m[0])
            m[1] = enc(m[1])
            m[2] = m[1] - m[0]
        if self._moment_gauge is not None:
            m[9] = self._moment_gauge(m[9])
        if self._shear_gauge is not None:
            m[11] = self._shear_gauge(m[11])
        if self._latency is not None:
            m = self._latency.push(m)
        self.y[:] = m

    def _update_outputs(self, measured=False):
        if not self._compute_outputs():
            # the outputs overflowed: freeze at the last state whose outputs were finite
            self._xu[:] = self._xu_good
        else:
            self._xu_good[:] = self._xu
            y, c = self.y_true, self.core.config
            if abs(y[8]) > c.torque_limit:
                self.torque_limit_exceeded += 1
            if (c.command_mode != 'position' and abs(y[0]) > c.position_limit
                    and self.fault != 'angle_limit'):
                self.fault = 'angle_limit'
                self._u_si = 0.0
                self._xu[self.core.n] = 0.0
        if self._sensors and not measured:
            self._measure()

    def joint_arrays(self):
        """Return (position, velocity, effort) lists of the published joint_states (SI)."""
        y = self.y.tolist()
        return y[0:4], y[4:8], y[8:12]

    # ------------------------------------------------------------ reconfiguring
    def snapshot(self):
        """Return a copy of everything that evolves (to :meth:`restore` later)."""
        return {'xu': self._xu.copy(), 'steps': self.steps, 'u_si': self._u_si,
                'last_cmd_step': self._last_cmd_step, 'tripped': self._tripped,
                'fault': self.fault, 'core': self.core, 'y_true': self.y_true.copy(),
                'y': self.y.copy(), 'held_current': self._held_current,
                'sensors': copy.deepcopy((self._moment_gauge, self._shear_gauge,
                                          self._latency))}

    def restore(self, snap):
        """Go back to a :meth:`snapshot` (its configuration and sensor states included)."""
        self.core = snap['core']
        self._xu = snap['xu'].copy()
        self._bind()
        self.steps = snap['steps']
        self._u_si = snap['u_si']
        self._last_cmd_step = snap['last_cmd_step']
        self._tripped = snap['tripped']
        self.fault = snap['fault']
        self._held_current = snap['held_current']
        self.y_true[:] = snap['y_true']
        self._y_good[:] = snap['y_true']
        self.y[:] = snap['y']
        self._moment_gauge, self._shear_gauge, self._latency = copy.deepcopy(snap['sensors'])

    def prepare(self, config):
        """
        Build the core of a new configuration off to the side (no change to the simulator).

        Parameters
        ----------
        config : SimConfig
            The candidate; physics_rate_hz, command_mode, the stiffening and the sensor
            settings must not change.

        Returns
        -------
        ModelCore
            To pass to :meth:`swap`.

        Raises
        ------
        ValueError
            If the configuration cannot be used, with the reason.

        """
        old = self.core.config
        for name in FIXED_WHILE_RUNNING:
            if getattr(config, name) != getattr(old, name):
                raise ValueError(f'{name} cannot change while running')
        return ModelCore(config)

    def swap(self, core):
        """
        Switch atomically to a prepared core, carrying the state over in SI.

        Angles, shaft twist, tip deflection and their rates keep their SI values; the held
        command keeps its SI value (re-validated against the new limits by clamping).  The
        sensor models go on (no new sample is taken at the swap).

        Parameters
        ----------
        core : ModelCore
            From :meth:`prepare`.

        """
        old = self.core
        x = core.map_state(self._xu[:old.n], old)
        xu = np.empty(core.n + 1)
        xu[:core.n] = x
        limit = core.config.command_limit
        u = max(-limit, min(limit, self._u_si))
        xu[core.n] = u * core.input_gain
        self.core, self._xu, self._u_si = core, xu, u
        self._bind()
        self.reconfigurations += 1
        self._update_outputs(measured=True)
