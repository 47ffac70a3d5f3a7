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
Public physics / control functions carry numpydoc Parameters and Returns with units.

Read from the source with ``ast`` (nothing is imported).  Checked, for every function and
every method of a public class defined in a module under ``physics/`` or ``control/`` whose
name does not start with ``_`` (properties are documented as attributes and skipped):

- it has a docstring;
- if it takes arguments (besides self / cls), a ``Parameters`` section lists every one of
  them (``name : type`` or ``a, b : type``; ``*args`` / ``**kw`` by their name);
- if its own body returns a value (or yields), a ``Returns`` (or ``Yields``) section;
- the unit rule: every Parameters entry whose type is numeric (``float``, ``complex``,
  ``array``, ``ndarray``, ``array_like``, ``number``) names its unit in its entry (type line or
  description): a bracket ``[rad/s]``, ``[N m]``, ``[-]`` (dimensionless), or the word
  ``dimensionless`` / ``nondimensional``.  Integers (counts, indices), strings, bools and
  objects (a model, a parameter set) need no unit.
"""

import ast
from pathlib import Path
import re

ROOT = Path(__file__).resolve().parents[1] / 'shaftbeam_ros'
FOLDERS = ('physics', 'control')
NUMERIC = re.compile(r'\b(float|complex|array|ndarray|array_like|number)\b')
UNIT = re.compile(r'\[[^\]\n]+\]|\bdimensionless\b|\bnondimensional\b', re.I)
SECTION_LINE = re.compile(r'^-{3,}$')


def _sections(doc):
    """Split a cleaned docstring into {section title: [lines]}."""
    lines = doc.splitlines()
    out, title = {}, None
    for i, line in enumerate(lines):
        if i + 1 < len(lines) and SECTION_LINE.match(lines[i + 1].strip()) and line.strip():
            title = line.strip()
            out[title] = []
        elif title is not None and not SECTION_LINE.match(line.strip()):
            out[title].append(line)
    return out


def _entries(lines):
    """Return [(names, type, text of the whole entry)] of a Parameters section."""
    entries = []
    for line in lines:
        if line and not line[0].isspace():
            head, _, typ = line.partition(' : ')
            names = [n.strip().lstrip('*') for n in head.split(',')]
            entries.append([names, typ.strip(), line])
        elif entries:
            entries[-1][2] += '\n' + line
    return entries


def _returns_value(fn):
    """Tell whether fn's own body (not nested functions) returns a value or yields."""
    stack = list(fn.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        if isinstance(node, ast.Return) and node.value is not None:
            if not (isinstance(node.value, ast.Constant) and node.value.value is None):
                return True
        if isinstance(node, (ast.Yield, ast.YieldFrom)):
            return True
        stack.extend(ast.iter_child_nodes(node))
    return False


def _arguments(fn, is_method):
    a = fn.args
    names = [x.arg for x in a.posonlyargs + a.args]
    decorators = {getattr(d, 'id', getattr(d, 'attr', None)) for d in fn.decorator_list}
    if is_method and 'staticmethod' not in decorators and names:
        names = names[1:]
    names += [x.arg for x in a.kwonlyargs]
    names += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
    return names, decorators


def check_function(fn, where, is_method=False):
    """
    Return the list of problems of one function's docstring.

    Parameters
    ----------
    fn : ast.FunctionDef
        The function.
    where : str
        Its location, for the messages.
    is_method : bool
        Whether the first argument is self / cls.

    Returns
    -------
    list of str
        One string per problem.

    """
    args, decorators = _arguments(fn, is_method)
    if decorators & {'property', 'setter', 'cached_property'}:
        return []
    doc = ast.get_docstring(fn)
    if not doc:
        return [f'{where}: no docstring']
    problems = []
    sec = _sections(doc)
    if args:
        if 'Parameters' not in sec:
            problems.append(f'{where}: no Parameters section (takes {", ".join(args)})')
        else:
            entries = _entries(sec['Parameters'])
            listed = {n for names, _, _ in entries for n in names}
            missing = [a for a in args if a not in listed]
            if missing:
                problems.append(f'{where}: Parameters does not list {", ".join(missing)}')
            for names, typ, text in entries:
                if NUMERIC.search(typ) and not UNIT.search(text):
                    problems.append(f'{where}: parameter {", ".join(names)} ({typ}) has no '
                                    "unit ('[m]', '[-]', 'dimensionless', ...)")
    if _returns_value(fn) and not ({'Returns', 'Yields'} & set(sec)):
        problems.append(f'{where}: returns a value but has no Returns section')
    return problems


def check_module(path):
    """Return the problems of every public function and method of one module."""
    tree = ast.parse(path.read_text(encoding='utf-8'), filename=str(path))
    rel = path.relative_to(ROOT.parent)
    problems = []
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            if not node.name.startswith('_'):
                problems += check_function(node, f'{rel}:{node.lineno} {node.name}')
        elif isinstance(node, ast.ClassDef) and not node.name.startswith('_'):
            for item in node.body:
                if (isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef))
                        and not item.name.startswith('_')):
                    problems += check_function(
                        item, f'{rel}:{item.lineno} {node.name}.{item.name}', True)
    return problems


def _modules():
    return sorted(p for f in FOLDERS for p in (ROOT / f).rglob('*.py'))


def test_public_physics_and_control_functions_document_parameters_returns_units():
    modules = _modules()
    assert len(modules) >= 12, f'found only {len(modules)} modules: the scan lost the package'
    problems = [p for m in modules for p in check_module(m)]
    print(f'modules: {len(modules)}, problems: {len(problems)}')
    assert not problems, '\n'.join(problems)


def test_checker_flags_planted_docstrings():
    src = '''
def no_doc(x):
    return x


def no_params(x):
    """Summary."""


def missing_one(x, y):
    """
    Summary.

    Parameters
    ----------
    x : int
        A count.

    """


def no_unit(length):
    """
    Summary.

    Parameters
    ----------
    length : float
        How long.

    Returns
    -------
    float
        The same.

    """
    return length


def no_returns():
    """Summary."""
    return 1.0


def good(length, ratio, n, *args, **kw):
    """
    Summary.

    Parameters
    ----------
    length : float
        How long [m].
    ratio : array_like
        Dimensionless ratios.
    n : int
        A count.
    *args, **kw : object
        Passed on.

    Returns
    -------
    float
        length [m].

    """
    def inner():
        return 1
    return length


def good_none(m):
    """
    Summary.

    Parameters
    ----------
    m : float
        Mass [kg].

    """
    return None
'''
    tree = ast.parse(src)
    found = {fn.name: check_function(fn, fn.name) for fn in tree.body}
    assert found['no_doc'] == ['no_doc: no docstring']
    assert found['no_params'] == ['no_params: no Parameters section (takes x)']
    assert found['missing_one'] == ['missing_one: Parameters does not list y']
    assert len(found['no_unit']) == 1 and 'has no unit' in found['no_unit'][0]
    assert found['no_returns'] == ['no_returns: returns a value but has no Returns section']
    assert found['good'] == []
    assert found['good_none'] == []
