# Copyright 2026 The safe_linkage Authors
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
The README and docs/ say what the code does.

``docs/ros2.md``'s interface and parameter tables are checked against the nodes themselves
(their publishers, subscriptions, services and parameter descriptors), the README's node
table against ``docs/ros2.md``; in the README, ``CHANGELOG.md`` and every ``docs/*.md``:
every relative link resolves inside the repository (file and heading), every
``safe-linkage`` command and option shown is one the command line accepts (and so is every
option described in a section whose heading names the command), every path of the
repository named exists, every pytest marker named is declared and every ``SAFE_LINKAGE_*``
variable named is read somewhere.
"""

import configparser
import contextlib
import io
from pathlib import Path
import re

import pytest

try:
    import rclpy
    from rclpy.parameter import Parameter
except ImportError as missing:  # the document checks need no ROS; the node checks fail
    rclpy, NO_RCLPY = None, missing

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / 'README.md'
ROS2_DOC = ROOT / 'docs' / 'ros2.md'
REQUIRED = ['README.md', 'CHANGELOG.md'] + [f'docs/{name}.md' for name in (
    'model', 'validation', 'ros2', 'bags', 'testing', 'benchmarks')]
DOCUMENTS = sorted({ROOT / name for name in REQUIRED if (ROOT / name).is_file()}
                   | set((ROOT / 'docs').glob('*.md')))

ROW = re.compile(r'^\| `([\w.]+)` \| ([^|]*) \| ([^|]*) \| ([^|]*) \| ([^|]*) \|$')
INTERFACE_ROW = re.compile(
    r'^\| (publishes|subscribes|service) \| `([\w/~]+)` \| `(\w+/(?:msg|srv)/\w+)` \|'
    r'([^|]*)\|([^|]*)\|$')
HEADING = re.compile(r'^`(\w+)` (parameters|interface):$')


def node_tables(path=ROS2_DOC):
    """
    Return the parameter and interface tables of a document.

    Returns
    -------
    tuple
        ``({node: {parameter: (default, unit, range)}}, {node: {(kind, name, type)}})``.
        A table belongs to the ```node` parameters:`` or ```node` interface:`` line
        right above it; any other line of text ends it.

    """
    params, interface, current = {}, {}, None
    for line in path.read_text(encoding='utf-8').splitlines():
        heading = HEADING.match(line)
        if heading:
            node, kind = heading.groups()
            table = params if kind == 'parameters' else interface
            assert node not in table, f'{path.name}: two {kind} tables for {node}'
            current = table.setdefault(node, {} if kind == 'parameters' else set())
            continue
        if not line.strip() or current is None:
            continue
        if not line.startswith('|'):
            current = None
            continue
        row, item = ROW.match(line), INTERFACE_ROW.match(line)
        if isinstance(current, dict) and row:
            current[row.group(1)] = tuple(x.strip() for x in row.group(2, 3, 4))
        elif isinstance(current, set) and item:
            current.add(item.group(1, 2, 3))
    return params, interface


def resolve(name, node):
    """Return the absolute name ``name`` has for ``node`` in the root namespace."""
    if name.startswith('~/'):
        return f'/{node}/{name[2:]}'
    return name if name.startswith('/') else '/' + name


def type_name(cls):
    """Return ``pkg/msg/Name`` (or ``pkg/srv/Name``) of a generated ROS interface class."""
    package, kind = cls.__module__.split('.')[:2]
    return f'{package}/{kind}/{cls.__name__}'


# --- the nodes against docs/ros2.md -------------------------------------------------------

def node_classes():
    """Return the four node classes whose tables docs/ros2.md holds."""
    from safe_linkage.nodes.arm_sim import ArmSim
    from safe_linkage.nodes.bag_recorder import BagRecorder
    from safe_linkage.nodes.impact_monitor import ImpactMonitor
    from safe_linkage.nodes.preload_controller import PreloadController
    return [ArmSim, PreloadController, ImpactMonitor, BagRecorder]


@pytest.fixture
def context():
    if rclpy is None:   # a dependency of the package: a failure naming the module, no skip
        pytest.fail(f'the node checks need rclpy (package.xml, requirements.txt): {NO_RCLPY}')
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture(params=['arm_sim', 'preload_controller', 'impact_monitor', 'bag_recorder'])
def node(request, context):
    """Build one node as the tables describe it (the recorder not recording)."""
    cls = {c.__name__: c for c in node_classes()}[{
        'arm_sim': 'ArmSim', 'preload_controller': 'PreloadController',
        'impact_monitor': 'ImpactMonitor', 'bag_recorder': 'BagRecorder'}[request.param]]
    overrides = ([Parameter('autostart', value=False)] if request.param == 'bag_recorder'
                 else [])
    built = cls(context=context, parameter_overrides=overrides)
    assert built.get_name() == request.param
    yield built
    built.destroy_node()


@pytest.mark.e2e
def test_parameter_tables_match_the_descriptors(node):
    from safe_linkage.nodes.params import scenario_keys
    tables = node_tables()[0]
    assert node.get_name() in tables, f'docs/ros2.md: no `{node.get_name()}` parameters table'
    table = tables[node.get_name()]
    own = set(node._parameters) - set(scenario_keys()) - {
        'scenario', 'use_sim_time', 'start_type_description_service'}
    assert set(table) == own
    for name, (default, unit, valid) in table.items():
        d = node.describe_parameter(name)
        value = True if name == 'autostart' else node.get_parameter(name).value
        if isinstance(value, float):
            assert float(default) == value, name
        elif isinstance(value, (bool, int)):
            assert default == str(value), name
        elif isinstance(value, str):
            assert default == repr(value), name
        if unit:
            assert f'[{unit}]' in d.description, name
        for r in list(d.floating_point_range) + list(d.integer_range):
            assert f'[{r.from_value:g}, {r.to_value:g}]' in valid, name
        assert ('read-only' in valid) == d.read_only, name


#: Made by rclpy for every node, not by the package.
RCLPY_OWN = {'/parameter_events', '/rosout'}
RCLPY_SERVICES = {'describe_parameters', 'get_parameter_types', 'get_parameters',
                  'get_type_description', 'list_parameters', 'set_parameters',
                  'set_parameters_atomically'}


@pytest.mark.e2e
def test_interface_tables_match_the_node(node):
    name = node.get_name()
    tables = node_tables()[1]
    assert name in tables, f'docs/ros2.md: no `{name}` interface table'
    documented = {(kind, resolve(topic, name), typ) for kind, topic, typ in tables[name]}
    actual = {('publishes', p.topic_name, type_name(p.msg_type)) for p in node.publishers}
    actual |= {('subscribes', s.topic_name, type_name(s.msg_type)) for s in node.subscriptions}
    actual |= {('service', resolve(s.srv_name, name), type_name(s.srv_type))
               for s in node.services}
    actual = {a for a in actual if a[1] not in RCLPY_OWN
              and a[1] not in {f'/{name}/{s}' for s in RCLPY_SERVICES}}
    try:
        import tf2_msgs  # noqa: F401
    except ImportError:
        # arm_sim publishes /tf and /tf_static only where tf2_msgs is installed (the docs
        # say so); here they are checked not to be published without it.
        tf = {d for d in documented if d[2] == 'tf2_msgs/msg/TFMessage'}
        assert not tf & actual
        documented -= tf
    assert sorted(documented - actual) == [], 'documented, but not made by the node'
    assert sorted(actual - documented) == [], 'made by the node, but not in docs/ros2.md'


def readme_node_rows():
    """Return ``{node: {kind: names}}`` from the README's table of nodes."""
    kinds = ('publishes', 'subscribes', 'service')
    rows = {}
    for line in README.read_text(encoding='utf-8').splitlines():
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        first = re.fullmatch(r'`(\w+)`', cells[0]) if line.startswith('| `') else None
        if first and len(cells) == 5:
            rows[first.group(1)] = {k: set(re.findall(r'`([^`]+)`', c))
                                    for k, c in zip(kinds, cells[2:])}
    return rows


def test_readme_node_table_agrees_with_docs():
    rows = readme_node_rows()
    interface = node_tables()[1]
    assert {'arm_sim', 'preload_controller', 'impact_monitor', 'bag_recorder'} <= set(rows)
    for node, kinds in rows.items():
        if node not in interface:
            continue  # bag_player, bringup: no interface table of their own
        for kind, names in kinds.items():
            have = {n for k, n, _ in interface[node] if k == kind}
            assert names <= have, f'README: {node} {kind} {sorted(names - have)}'


# --- every document: links, commands, paths, markers, variables ---------------------------

def slug(heading):
    """Return the anchor GitHub gives a Markdown heading."""
    text = re.sub(r'[^\w\- ]', '', heading.strip().lower().replace('`', ''))
    return text.replace(' ', '-')


def anchors(path):
    """Return every heading anchor of a Markdown file (repeats get -1, -2, ...)."""
    seen, out, fenced = {}, set(), False
    for line in path.read_text(encoding='utf-8').splitlines():
        if line.startswith('```'):
            fenced = not fenced
        heading = None if fenced else re.match(r'^#{1,6} (.+)$', line)
        if heading:
            base = slug(heading.group(1))
            n = seen.get(base, 0)
            seen[base] = n + 1
            out.add(base if n == 0 else f'{base}-{n}')
    return out


def sections(path):
    """
    Yield the sections of a Markdown file, split at its headings.

    Returns
    -------
    iterator
        ``(heading, [(line number, line), ...])``; the text before the first heading has
        the heading ``''``. Lines of fenced code blocks are kept, marked by a leading NUL.

    """
    heading, lines, fenced = '', [], False
    for number, line in enumerate(path.read_text(encoding='utf-8').splitlines(), 1):
        if line.startswith('```'):
            fenced = not fenced
            continue
        if not fenced and re.match(r'^#{1,6} ', line):
            yield heading, lines
            heading, lines = line.lstrip('#').strip(), []
        else:
            lines.append((number, '\0' + line if fenced else line))
    yield heading, lines


def spans(lines):
    """Yield ``(line number, text)`` of every code span and fenced code line of some lines."""
    prose = []
    for number, line in lines:
        if line.startswith('\0'):
            yield number, line[1:].removeprefix('$ ')
            continue
        prose.append((number, line))
    # A code span may wrap onto the next line of its paragraph: join the lines, then map
    # each span back to the line it starts on.
    text, starts = '', []
    for number, line in prose:
        starts.append((len(text), number))
        text += line + '\n'
    for match in re.finditer(r'`((?:[^`\n]|\n(?!\n))+)`', text):
        number = max(n for offset, n in starts if offset <= match.start())
        yield number, match.group(1).replace('\n', ' ')


def code_fragments(path):
    """Yield ``(line number, text)`` of every code span and fenced code line of a file."""
    for _, lines in sections(path):
        yield from spans(lines)


def test_every_document_exists():
    assert [name for name in REQUIRED if not (ROOT / name).is_file()] == []


@pytest.mark.parametrize('doc', DOCUMENTS, ids=lambda p: p.name)
def test_links_resolve_inside_the_repository(doc):
    text = re.sub(r'```.*?```', '', doc.read_text(encoding='utf-8'), flags=re.S)
    bad = []
    for target in re.findall(r'\]\(([^)\s]+)\)', text):
        if re.match(r'https?://', target):
            continue
        file_part, _, anchor = target.partition('#')
        path = (doc.parent / file_part).resolve() if file_part else doc
        if ROOT not in path.parents and path != ROOT:
            bad.append(f'{target}: outside the repository')
        elif not path.exists():
            bad.append(f'{target}: no such file')
        elif anchor and path.suffix == '.md' and anchor not in anchors(path):
            bad.append(f'{target}: no heading #{anchor} in {path.name}')
    assert bad == [], doc.name
    assert '../shared' not in doc.read_text(encoding='utf-8'), (
        f'{doc.name} cites ../shared, which a user of the package does not have')


def shown_commands():
    """Return ``{(command, sub): {option: [where, ...]}}`` of every safe-linkage call shown."""
    found = {}
    for doc in DOCUMENTS:
        for number, text in code_fragments(doc):
            for match in re.finditer(r'(?<![\w-])safe-linkage((?: +[^\s#|;&]+)*)', text):
                words = match.group(1).split()
                if not words or not re.fullmatch(r'[a-z][\w-]*', words[0]):
                    continue
                sub = (words[1] if words[0] == 'bag' and len(words) > 1
                       and re.fullmatch(r'[a-z]+', words[1]) else '')
                options = found.setdefault((words[0], sub), {})
                for word in words[1:]:
                    option = re.match(r'^(--?[A-Za-z][\w-]*)', word.lstrip('['))
                    if option:
                        options.setdefault(option.group(1), []).append(
                            f'{doc.name}:{number}')
                options.setdefault('', []).append(f'{doc.name}:{number}')
    return found


SHOWN = shown_commands()


def help_text(argv):
    """Return the help ``safe-linkage ARGV --help`` prints, or None if it is refused."""
    from safe_linkage.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(list(argv) + ['--help'])
        except SystemExit as done:
            if done.code:
                return None
    return out.getvalue()


@pytest.mark.parametrize('command', sorted(SHOWN), ids=lambda c: ' '.join(filter(None, c)))
def test_commands_shown_exist(command):
    argv = [w for w in command if w]
    where = SHOWN[command]['']
    text = help_text(argv)
    assert text is not None, f'safe-linkage {" ".join(argv)} is refused (shown at {where})'
    accepted = set(re.findall(r'(?<![\w-])(--?[A-Za-z][\w-]*)', text))
    unknown = {o: w for o, w in SHOWN[command].items() if o and o not in accepted}
    assert unknown == {}, f'options safe-linkage {" ".join(argv)} does not take'


def commands():
    """Return the commands ``safe-linkage --help`` lists."""
    listed = help_text([]).split('positional arguments:')[1].split('options:')[0]
    return set(re.findall(r'^ {4}([a-z][\w-]*)', listed, flags=re.M))


def section_options():
    """
    Return the options shown in the sections whose heading names commands.

    Returns
    -------
    dict
        ``{(document, heading): ({(command, sub), ...}, {option: line number})}``: every
        option a code span of the section starts with, as ``--cfc CLASS`` or ``-r, --rate``.

    """
    known = commands()
    found = {}
    for doc in DOCUMENTS:
        for heading, lines in sections(doc):
            named = set()
            for span in re.findall(r'`([^`]+)`', heading):
                words = span.split()
                words = words[1:] if words[:1] == ['safe-linkage'] else words
                if not words:
                    continue
                if words[0] in known:
                    named.add((words[0], words[1] if words[0] == 'bag' and len(words) > 1
                               and not words[1].startswith('-') else ''))
            if not named:
                continue
            options = {}
            for number, text in spans(lines):
                if not text.startswith('-'):
                    continue
                for option in re.findall(r'(?:^|[\s,/])(--?[A-Za-z][\w-]*)', text):
                    options.setdefault(option, number)
            for _, text in spans([(0, heading)]):  # as `simulate --json` in a heading
                options.update(dict.fromkeys(re.findall(r'(?<=\s)(--?[A-Za-z][\w-]*)', text), 0))
            if options:
                found[(doc.name, heading)] = (named, options)
    return found


SECTIONS = section_options()
#: The commands that run a node, and so take ROS arguments after ``--ros-args``.
NODE_COMMANDS = {('run', ''), ('bag', 'play')}


@pytest.mark.parametrize('section', sorted(SECTIONS), ids=lambda s: f'{s[0]}: {s[1]}')
def test_options_described_exist(section):
    named, options = SECTIONS[section]
    accepted = set()
    for command in sorted(named):
        argv = [w for w in command if w]
        text = help_text(argv)
        assert text is not None, f'safe-linkage {" ".join(argv)} is refused'
        accepted |= set(re.findall(r'(?<![\w-])(--?[A-Za-z][\w-]*)', text))
        if command in NODE_COMMANDS:
            accepted.add('--ros-args')  # rclpy takes the ROS arguments that follow it
    unknown = {o: n for o, n in options.items() if o not in accepted}
    assert unknown == {}, f'{section[0]}: options no command of "{section[1]}" takes (line)'


REPO_PATH = re.compile(r'^(?:\./)?((?:scripts|bench|test|config|launch|safe_linkage|docs|\.ci)'
                       r'/[^\s]*|README\.md|CHANGELOG\.md|LICENSE|requirements\.txt'
                       r'|constraints\.txt|package\.xml|setup\.py|setup\.cfg|pytest\.ini)$')


def named_paths():
    """Return ``{path: where}`` of every repository path a code span or code line names."""
    found = {}
    for doc in DOCUMENTS:
        for number, text in code_fragments(doc):
            for word in text.split():
                match = REPO_PATH.match(word.strip('"\'(),;:'))
                if match:
                    found.setdefault(match.group(1), f'{doc.name}:{number}')
    return found


@pytest.mark.parametrize('path', sorted(named_paths()))
def test_paths_named_exist(path):
    pattern = re.sub(r'<[^>]+>', '*', path).rstrip('/')
    present = list(ROOT.glob(pattern)) if '*' in pattern else (ROOT / pattern).exists()
    assert present, f'{path} (named at {named_paths()[path]}) is not in the repository'


def named_markers():
    """Return every pytest marker a ``-m`` expression in the documents names."""
    found = set()
    for doc in DOCUMENTS:
        for _, text in code_fragments(doc):
            for expr in re.findall(r'(?:scripts/test|pytest)\b.*?-m +("[^"]+"|\'[^\']+\'|\S+)',
                                   text):
                found |= set(re.findall(r'\w+', expr)) - {'and', 'or', 'not'}
    return found


@pytest.mark.parametrize('marker', sorted(named_markers()))
def test_markers_named_are_declared(marker):
    ini = configparser.ConfigParser()
    ini.read(ROOT / 'pytest.ini')
    declared = {line.split(':')[0].strip()
                for line in ini['pytest']['markers'].splitlines() if line.strip()}
    assert marker in declared


def test_environment_variables_named_are_read():
    named = set()
    for doc in DOCUMENTS:
        named |= set(re.findall(r'SAFE_LINKAGE_[A-Z_]+', doc.read_text(encoding='utf-8')))
    code = ''.join(p.read_text(encoding='utf-8', errors='replace')
                   for folder in ('safe_linkage', 'test', 'bench', 'scripts', '.ci')
                   for p in (ROOT / folder).rglob('*') if p.is_file() and p.suffix in (
                       '.py', '', '.sh') and p != Path(__file__).resolve())
    assert named
    assert sorted(v for v in named if v not in code) == []


def test_readme_is_a_manual():
    lines = README.read_text(encoding='utf-8').splitlines()
    assert len(lines) <= 250, 'README.md is the manual; reference and figures go to docs/'
    assert './scripts/demo' in README.read_text(encoding='utf-8')
    assert './scripts/test' in README.read_text(encoding='utf-8')
    # CI runs exactly the README's test command.
    assert './scripts/test' in (ROOT / '.ci' / 'run').read_text(encoding='utf-8')
