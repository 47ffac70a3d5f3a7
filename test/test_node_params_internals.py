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
The one use of rclpy internals in the package: a Node's parameter overrides.

:func:`shaftbeam_ros.ros.node_params.parameter_overrides` reads rclpy's private
``Node._parameter_overrides`` (no public accessor in Jazzy).  These tests fail, loudly, if
rclpy stops keeping the overrides there or stops declaring parameters from that dict.
"""

import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

from shaftbeam_ros.ros import node_params


@pytest.fixture
def context(ros_domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=['--ros-args', '-p', 'from_cli:=3'])
    yield ctx
    rclpy.try_shutdown(context=ctx)


def test_overrides_are_the_dict_declare_parameter_reads(context):
    node = Node('overrides_probe', context=context,
                parameter_overrides=[Parameter('given', Parameter.Type.INTEGER, 5)])
    try:
        ov = node_params.parameter_overrides(node)
        assert set(ov) >= {'given', 'from_cli'}
        assert ov['given'].value == 5 and ov['from_cli'].value == 3
        # a change to the dict is what a later declaration sees (the coercion relies on it)
        ov['given'] = Parameter('given', Parameter.Type.DOUBLE, 5.0)
        assert node.declare_parameter('given', 0.0).value == 5.0
    finally:
        node.destroy_node()


def test_integer_override_of_a_double_parameter_is_coerced(context):
    node = Node('coerce_probe', context=context,
                parameter_overrides=[Parameter('K', Parameter.Type.INTEGER, 5)])
    try:
        node_params._coerce_integer_overrides(node)
        got = node.declare_parameter('K', 1.0)
        assert got.type_ == Parameter.Type.DOUBLE and got.value == 5.0
    finally:
        node.destroy_node()


def test_missing_internals_fail_loudly():
    class NotANode:
        pass
    with pytest.raises(RuntimeError, match='_parameter_overrides'):
        node_params.parameter_overrides(NotANode())
