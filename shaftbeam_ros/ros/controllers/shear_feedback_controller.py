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
shear_feedback_controller: beam-root shear force feedback added to the motor command.

Law (SI), F_y = ``beam_root_wrench`` force.y [N] (the load the disk exerts on the beam,
positive in the direction of positive rotation), dF_y/dt its dirty derivative
s / (rate_filter s + 1):

- position mode: theta_ref = theta_t + k_f F_y + k_r dF_y/dt   [rad]
- torque mode:   tau_m = k_p (theta_t - theta_m) + k_d (theta_t' - theta_m')
                         + k_f F_y + k_r dF_y/dt               [N m]

after Diken's shear-force feedback to the servo (J. Sound Vib. 232(3), 2000) and Luo &
Guo's shear force feedback (IEEE TAC 42(1), 1997).  At rest F_y = 0, so the motor still
settles on theta_t.  Gains, their choice and the closed-loop eigenvalues:
``shaftbeam_ros.control.laws`` and docs/experiments.md.  One command is published per
(joint_states, beam_root_wrench) pair of the same stamp.  A pair whose shear (or, in torque
mode, motor position / velocity) is missing, not finite or beyond
``shaftbeam_ros.control.laws.MAX_INPUT`` gets no command, is counted in ``refused`` and leaves
the rate filter as it was.  The law is :class:`shaftbeam_ros.control.law.ShearLaw` (the same
object runs offline: :func:`shaftbeam_ros.control.closed_loop.run`).
"""

import sys

from .base import CommandNode, describe, run
from ...control.law import ShearLaw
from ...control.laws import ShearGains


class ShearFeedbackController(CommandNode):
    """Shear (and shear-rate) feedback on top of the target (position) or a PD (torque)."""

    def __init__(self, node_name='shear_feedback_controller', **kwargs):
        super().__init__(node_name, **kwargs)
        p = self.declare_parameter
        p('k_f', 0.0, describe('shear gain k_f: rad/N (position mode) or N m/N (torque '
                               'mode); 0 = feedback off', -1.0e6, 1.0e6))
        p('k_r', 0.0, describe('shear-rate gain k_r: rad s/N or N m s/N', -1.0e6, 1.0e6))
        p('rate_filter', 0.005, describe('time constant of the shear-rate filter [s]',
                                         1.0e-6, 10.0))
        p('kp', 0.0, describe('torque mode: PD proportional gain [N m/rad]', 0.0, 1.0e6))
        p('kd', 0.0, describe('torque mode: PD derivative gain [N m s/rad]', 0.0, 1.0e6))
        p('command_limit', 0.0, describe('|command| saturation [rad or N m] (0 = none)',
                                         0.0, 1.0e6))
        p('shear_source', 'wrench', describe(
            "'wrench': beam_root_wrench force.y; 'joint_states': effort of beam_tip",
            choices=('wrench', 'joint_states')))
        g = self.get_parameter
        self.source = g('shear_source').value
        if self.source not in ('wrench', 'joint_states'):
            raise ValueError(f'shear_source must be wrench or joint_states, got {self.source!r}')
        gains = ShearGains(k_f=g('k_f').value, k_r=g('k_r').value,
                           rate_filter=g('rate_filter').value, k_p=g('kp').value,
                           k_d=g('kd').value)
        self.law = ShearLaw(self.trajectory, gains, self.mode, g('command_limit').value,
                            self.source)
        self.get_logger().info(
            f'{self.mode} mode: k_f = {gains.k_f:g}, k_r = {gains.k_r:g}, T_f = '
            f'{gains.rate_filter:g} s, k_p = {gains.k_p:g}, k_d = {gains.k_d:g}; shear from '
            f'{self.source}')


def main(args=None):
    """Run shear_feedback_controller."""
    return run(ShearFeedbackController, args)


if __name__ == '__main__':
    sys.exit(main())
