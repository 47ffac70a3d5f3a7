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
What a recording needs from the ROS graph: the offered QoS of a topic's real publishers.

rosbag2 stores, per topic, the QoS profiles its publishers offer (read from the graph:
``get_publishers_info_by_topic`` -> ``qos_profile``), so that ``ros2 bag play`` offers the
same.  :func:`offered_qos` converts them to rosbags' :class:`~rosbags.interfaces.Qos` for
:meth:`shaftbeam_ros.bags.bag_io.BagWriter.set_offered_qos`.  Durations are kept as the graph
reports them (Jazzy's infinite is 9223372036 s 854775807 ns, as rosbag2 writes it).
"""

from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)

_NS = 1_000_000_000


def _time(duration):
    ns = int(getattr(duration, 'nanoseconds', 0))
    sec, nsec = divmod(max(ns, 0), _NS)
    return QosTime(sec, nsec)


def _enum(target, policy, default):
    try:
        return target[getattr(policy, 'name', str(policy))]
    except KeyError:
        return default


def to_rosbags(profile):
    """
    Convert an rclpy QoSProfile to a rosbags Qos (every policy, by name).

    Parameters
    ----------
    profile : rclpy.qos.QoSProfile
        A profile, e.g. the ``qos_profile`` of a TopicEndpointInfo.

    Returns
    -------
    rosbags.interfaces.Qos
        The same profile.

    """
    return Qos(_enum(QosHistory, profile.history, QosHistory.UNKNOWN), int(profile.depth),
               _enum(QosReliability, profile.reliability, QosReliability.UNKNOWN),
               _enum(QosDurability, profile.durability, QosDurability.UNKNOWN),
               _time(profile.deadline), _time(profile.lifespan),
               _enum(QosLiveliness, profile.liveliness, QosLiveliness.UNKNOWN),
               _time(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


def offered_qos(node, topic):
    """
    Return the offered QoS of every publisher of a topic now (empty if none or on error).

    Parameters
    ----------
    node : rclpy.node.Node
        Any node of the graph.
    topic : str
        Absolute topic name.

    Returns
    -------
    list of rosbags.interfaces.Qos
        One profile per publisher, in the graph's order.

    """
    try:
        infos = node.get_publishers_info_by_topic(topic)
    except Exception:       # noqa: B902 - the graph changed under the query / shutdown
        return []
    return [to_rosbags(i.qos_profile) for i in infos]
