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
Every local link of README.md and docs/*.md resolves; docs/architecture.md lists every module.

The file exists, and a #fragment names a heading of the target (GitHub's anchor rule: lower
case, punctuation dropped, spaces to -).

Links inside fenced code blocks and inline code are not links; http(s) / mailto links are
not checked (no network in tests).
"""

from pathlib import Path
import re

ROOT = Path(__file__).resolve().parents[1]
LINK = re.compile(r'!?\[[^\]]*\]\(([^)\s]+)(?:\s+"[^"]*")?\)')
HEADING = re.compile(r'^#{1,6}\s+(.*?)\s*#*\s*$')


def _strip_code(text):
    out, fence = [], False
    for line in text.splitlines():
        if line.lstrip().startswith('```'):
            fence = not fence
            out.append('')
            continue
        out.append('' if fence else re.sub(r'`[^`]*`', '', line))
    return out


def _raw_headings_text(path):
    # headings may contain inline code: keep it for the anchor (GitHub keeps the words)
    text = path.read_text(encoding='utf-8')
    fence, lines = False, []
    for line in text.splitlines():
        if line.lstrip().startswith('```'):
            fence = not fence
            continue
        if not fence:
            lines.append(line)
    return lines


def heading_anchors(path):
    """Return the anchors of a Markdown file's headings (inline code kept as words)."""
    seen, out = {}, set()
    for line in _raw_headings_text(path):
        m = HEADING.match(line)
        if not m:
            continue
        raw = m.group(1).replace('`', '')
        slug = re.sub(r'[^\w\- ]', '', raw.lower(), flags=re.U).replace(' ', '-')
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f'{slug}-{n}')
    return out


def broken_links(files):
    """Return 'file: link (reason)' for every local link that does not resolve."""
    bad = []
    for md in files:
        for lineno, line in enumerate(_strip_code(md.read_text(encoding='utf-8')), 1):
            for target in LINK.findall(line):
                if re.match(r'^[a-z][a-z0-9+.-]*:', target):
                    continue                     # http:, https:, mailto:
                path, _, frag = target.partition('#')
                dest = (md.parent / path).resolve() if path else md
                where = f'{md.relative_to(ROOT)}:{lineno}: {target}'
                if not dest.exists():
                    bad.append(f'{where} (no such file)')
                elif frag and dest.suffix == '.md' and frag not in heading_anchors(dest):
                    bad.append(f'{where} (no heading #{frag})')
    return bad


def _docs():
    return [ROOT / 'README.md'] + sorted((ROOT / 'docs').glob('*.md'))


def test_every_local_link_resolves():
    files = _docs()
    assert len(files) >= 10, f'found only {len(files)} Markdown files'
    n = sum(len(LINK.findall(line)) for f in files
            for line in _strip_code(f.read_text(encoding='utf-8')))
    print(f'files: {len(files)}, links: {n}')
    assert n >= 30, f'found only {n} links: the scan is broken'
    bad = broken_links(files)
    assert not bad, '\n'.join(bad)


def test_checker_flags_planted_broken_links(tmp_path):
    (tmp_path / 'docs').mkdir()
    (tmp_path / 'docs' / 'a.md').write_text('# A title\n\n## Two `words` here\n',
                                            encoding='utf-8')
    md = tmp_path / 'README.md'
    md.write_text('[ok](docs/a.md) [ok](docs/a.md#two-words-here) [ok](#top)\n'
                  '# Top\n'
                  '[bad](docs/b.md) [bad](docs/a.md#nope) ![bad](img.png)\n'
                  '`[code](missing.md)` [web](https://example.org/x)\n'
                  '```\n[fenced](missing.md)\n```\n', encoding='utf-8')
    global ROOT
    saved, ROOT = ROOT, tmp_path
    try:
        bad = broken_links([md])
    finally:
        ROOT = saved
    assert [b.split(': ', 1)[1] for b in bad] == [
        'docs/b.md (no such file)', 'docs/a.md#nope (no heading #nope)',
        'img.png (no such file)'], bad


def test_architecture_lists_every_module():
    """docs/architecture.md names every module of the package, and none that is gone."""
    doc = (ROOT / 'docs' / 'architecture.md').read_text()
    pkg = ROOT / 'shaftbeam_ros'
    modules = {p.relative_to(pkg).as_posix() for p in pkg.rglob('*.py')
               if p.name != '__init__.py'}
    listed = set(re.findall(r'^\| `([\w/]+\.py)` \|', doc, flags=re.M))
    assert not modules - listed, f'missing in docs/architecture.md: {sorted(modules - listed)}'
    assert not listed - modules, f'gone but listed: {sorted(listed - modules)}'


IMPORT = re.compile(r'^\s*(?:from (shaftbeam_ros[\w.]*) import ([\w, ]+)'
                    r'|import (shaftbeam_ros[\w.]*))', flags=re.M)


def test_the_imports_the_docs_show_exist():
    """Every ``from shaftbeam_ros... import ...`` in README.md and docs/*.md resolves."""
    import importlib
    checked, bad = 0, []
    for path in [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]:
        for m in IMPORT.finditer(path.read_text()):
            module = m.group(1) or m.group(3)
            names = [n.strip() for n in (m.group(2) or '').split(',') if n.strip()]
            try:
                mod = importlib.import_module(module)
            except ImportError as exc:
                bad.append(f'{path.name}: {m.group(0).strip()} ({exc})')
                continue
            for name in names:
                checked += 1
                if not hasattr(mod, name):
                    try:
                        importlib.import_module(f'{module}.{name}')
                    except ImportError:
                        bad.append(f'{path.name}: {m.group(0).strip()} ({name} not there)')
    assert checked >= 10, f'only {checked} imported names found: is the pattern right?'
    assert not bad, bad
