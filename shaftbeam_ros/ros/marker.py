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
The beam marker of sim_node: the disk rim and the deflected beam as one LINE_STRIP.

:class:`BeamMarker` holds the body-frame geometry of one model core (the beam's mode
shapes at ``marker_points`` stations, the rim circle) and one Marker message whose points
it rewrites for each state: rotated by the disk angle into the fixed ``base_frame_id``.
"""

import math

from geometry_msgs.msg import Point
import numpy as np
from visualization_msgs.msg import Marker

from ..sim.core import beam_shape_matrix
from ..sim.simulator import NS_PER_S


class BeamMarker:
    """
    Marker geometry of one model core, and the message it fills.

    Parameters
    ----------
    core : object
        The simulator's model core (``core.model``, ``core.config.params``).
    n_pts : int
        Points along the beam.
    frame_id : str
        Frame of the marker (fixed, on the shaft axis).
    ns : str
        Marker namespace (the node's fully qualified name).

    Attributes
    ----------
    core : object
        The core this geometry belongs to.
    msg : visualization_msgs.msg.Marker
        The message (rewritten by :meth:`update`).

    """

    def __init__(self, core, n_pts, frame_id, ns):
        xi = np.linspace(0.0, 1.0, n_pts)
        p = core.config.params
        lb, r = p.beam_length, p.r_ratio * p.beam_length
        a = np.linspace(0.0, 2.0 * math.pi, 25) if r > 0.0 else np.zeros(0)
        circle = np.column_stack([r * np.cos(a), r * np.sin(a)])
        m = Marker()
        m.header.frame_id = frame_id
        m.ns = ns
        m.id = 0
        m.type = Marker.LINE_STRIP
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = 0.01 * lb
        m.color.r, m.color.g, m.color.b, m.color.a = 0.2, 0.6, 1.0, 1.0
        m.points = [Point() for _ in range(len(circle) + n_pts)]
        self.core = core
        self.shape = lb * beam_shape_matrix(core.model, xi)      # [m] per modal coordinate
        self.circle = circle
        self.radial = r + xi * lb                                 # [m] from the axis
        self.msg = m

    def update(self, x, theta_d, t_ns):
        """
        Draw one state into the message.

        Parameters
        ----------
        x : numpy.ndarray
            The model state (modal coordinates first).
        theta_d : float
            Disk angle [rad].
        t_ns : int
            Sim time [ns] (the stamp).

        Returns
        -------
        visualization_msgs.msg.Marker or None
            The message; None if the state is not finite (the last marker stands).

        """
        with np.errstate(all='ignore'):
            body = np.vstack([self.circle, np.column_stack([self.radial, self.shape @ x])])
        if not (math.isfinite(theta_d) and np.isfinite(body).all()):
            # only reachable between an injected/corrupt state and the next physics step,
            # which restores the last finite state: keep the last marker instead
            return None
        m = self.msg
        c, s = math.cos(theta_d), math.sin(theta_d)
        xs = (c * body[:, 0] - s * body[:, 1]).tolist()
        ys = (s * body[:, 0] + c * body[:, 1]).tolist()
        for pt, px, py in zip(m.points, xs, ys):
            pt.x, pt.y = px, py
        st = m.header.stamp
        st.sec, st.nanosec = divmod(t_ns, NS_PER_S)
        return m
