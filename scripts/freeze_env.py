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
Print ``name==version`` of every installable distribution of this interpreter's venv.

Like ``pip freeze``, but without the distributions that are files of another one: the
PyPI ROS wheels (``ros-sensor-msgs``, ...) ship ``sensor_msgs-5.3.6-py3.11.egg-info`` and
the like, which ``pip freeze`` lists as packages of their own although no index has them.
Only the venv's own site-packages are listed (not PYTHONPATH, not the system's).  ``--all``
also lists pip, setuptools and wheel.  Used by scripts/lock.sh and scripts/setup.sh.
"""

from importlib import metadata
import os
import sys
import sysconfig

TOOLS = {'pip', 'setuptools', 'wheel', 'distribute'}


def _norm(name):
    return name.lower().replace('_', '-').replace('.', '-')


def main(argv):
    """Print the venv's distributions; return the exit code."""
    everything = '--all' in argv
    site = sorted({os.path.realpath(sysconfig.get_paths()[k]) for k in ('purelib', 'platlib')})
    dists = list(metadata.distributions(path=site))
    shipped = set()     # (name, version) of egg-info folders in some wheel's RECORD
    for d in dists:
        if d.read_text('RECORD') is None:
            continue
        for f in d.files or ():
            top = f.parts[0] if len(f.parts) > 1 else ''
            if top.endswith('.egg-info'):
                name, _, rest = top[:-len('.egg-info')].partition('-')
                shipped.add((_norm(name), rest.partition('-')[0]))
    out = {}
    for d in dists:
        name = d.metadata['Name']
        if not name or (_norm(name), d.version) in shipped:
            continue
        if _norm(name) in TOOLS and not everything:
            continue
        out.setdefault(_norm(name), f'{name}=={d.version}')
    for key in sorted(out):
        print(out[key])
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
