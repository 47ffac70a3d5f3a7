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
Launch one simulated rig, optionally with RViz and a package controller.

    ros2 launch shaftbeam_ros sim.launch.py preset:=bench_rig namespace:=rig1 rviz:=true
    ros2 launch shaftbeam_ros sim.launch.py controller:=step step_value:=1.5708

Full ROS 2 installs only (launch, launch_ros; rviz:=true also robot_state_publisher, xacro
and rviz2).  Every argument is listed in docs/interface.md ("Launch and ros2_control").
Nothing in the package depends on this file; ``ros2 run shaftbeam_ros sim_node`` does the
same without launch.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGS = (
    ('namespace', '', 'namespace of the rig (e.g. rig1)'),
    ('preset', 'paper_fig6', 'preset in share/shaftbeam_ros/config'),
    ('config_file', '', 'YAML parameter file read by sim_node (overrides preset)'),
    ('params_file', '', 'ROS --params-file for sim_node and the controller (keys /**/<node>)'),
    ('command_mode', 'position', 'position | torque | voltage'),
    ('lockstep', 'false', 'advance one control period per command'),
    ('realtime_factor', '1.0', '1 = wall clock, > 1 faster, 0 = as fast as possible'),
    ('publish_clock', 'true', 'publish the sim time on clock (forced on by use_sim_time)'),
    ('rviz', 'false', 'start robot_state_publisher and RViz (rviz/shaftbeam.rviz)'),
    # default: the value of rviz (stamps are sim time: RViz needs the sim's clock)
    ('use_sim_time', LaunchConfiguration('rviz'), 'other nodes follow the sim clock; '
     'default: the value of rviz'),
    ('controller', 'none', 'none | step | pd | shear: a package controller next to the sim'),
    ('step_value', '1.5707963267948966', 'step target of the controller [rad]'),
    ('log_level', 'info', 'log level of every node (debug | info | warn | error)'),
)


def _flag(context, name):
    value = context.launch_configurations[name].strip().lower()
    if value not in ('true', 'false'):
        raise ValueError(f'{name} must be true or false, got {value!r}')
    return value == 'true'


def launch_setup(context):
    """Build the nodes from the evaluated arguments (validated: a bad value stops launch)."""
    from shaftbeam_ros.parameters import robot_description as rd
    cfg = context.launch_configurations
    ns = cfg['namespace']
    log = ['--log-level', cfg['log_level']]
    use_sim_time, rviz = _flag(context, 'use_sim_time'), _flag(context, 'rviz')
    params_file = cfg['params_file']
    extra_files = [params_file] if params_file else []
    sim_params = {
        'preset': cfg['preset'], 'config_file': cfg['config_file'],
        'command_mode': cfg['command_mode'], 'lockstep': _flag(context, 'lockstep'),
        'realtime_factor': float(cfg['realtime_factor']),
        'publish_clock': _flag(context, 'publish_clock') or use_sim_time,
    }
    sim_remaps = [('clock', '/clock')] if use_sim_time else []
    nodes = [Node(package='shaftbeam_ros', executable='sim_node', name='sim_node',
                  namespace=ns, parameters=[sim_params, *extra_files], ros_arguments=log,
                  remappings=sim_remaps, output='screen', emulate_tty=True)]
    spec = rd.controller_node(cfg['controller'], cfg['command_mode'], cfg['step_value'])
    if spec is not None:
        exe, params = spec
        nodes.append(Node(package='shaftbeam_ros', executable=exe, name=exe, namespace=ns,
                          parameters=[params, {'use_sim_time': use_sim_time},
                                      *extra_files],
                          ros_arguments=log, output='screen', emulate_tty=True))
    if rviz:
        urdf = rd.robot_description(rd.xacro_mappings(cfg['preset'], cfg['config_file']))
        tf = [('/tf', 'tf'), ('/tf_static', 'tf_static')] if ns else []
        nodes.append(Node(package='robot_state_publisher', executable='robot_state_publisher',
                          namespace=ns, parameters=[{'robot_description': urdf,
                                                     'use_sim_time': use_sim_time}],
                          remappings=tf, ros_arguments=log, output='screen'))
        names = ('robot_description', 'beam_marker', 'beam_root_wrench')
        topics = [(f'/{t}', t) for t in names] if ns else []
        nodes.append(Node(package='rviz2', executable='rviz2', namespace=ns,
                          arguments=['-d', str(rd.share_file(rd.RVIZ_CONFIG))],
                          ros_arguments=log,
                          parameters=[{'use_sim_time': use_sim_time}],
                          remappings=tf + topics, output='screen'))
    return nodes


def generate_launch_description():
    """Declare the arguments; the nodes are built once they are evaluated."""
    args = [DeclareLaunchArgument(name, default_value=default, description=desc)
            for name, default, desc in ARGS]
    return LaunchDescription([*args, OpaqueFunction(function=launch_setup)])
