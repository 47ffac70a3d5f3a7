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


"""The executors the package's nodes spin, by the names of the ``executor`` parameter."""

from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

#: Executor kinds, as the ``executor`` parameter names them.
KINDS = ('events', 'single_threaded', 'multi_threaded')


def make_executor(kind='events', context=None):
    """
    Build an executor.

    Parameters
    ----------
    kind : {'events', 'single_threaded', 'multi_threaded'}
        Executor kind.  'events' is rclpy's EventsExecutor (``rclpy.experimental``); an
        rclpy without it gets a SingleThreadedExecutor (the same node, at a higher CPU
        cost).
    context : rclpy.context.Context, optional
        Context (default: the global one).

    Returns
    -------
    rclpy.executors.Executor
        The executor.

    Raises
    ------
    ValueError
        If ``kind`` is not one of :data:`KINDS`.

    """
    if kind not in KINDS:
        raise ValueError(f"executor must be one of {', '.join(KINDS)}, got {kind!r}")
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            return SingleThreadedExecutor(context=context)
        return EventsExecutor(context=context)
    if kind == 'multi_threaded':
        return MultiThreadedExecutor(context=context)
    return SingleThreadedExecutor(context=context)
