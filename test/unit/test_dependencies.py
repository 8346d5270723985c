"""Every module a file imports and every ROS tool it calls comes from a declared dependency.

Declared means: a key of package.xml of the right depend type (what a node runs with must be
an exec_depend or depend, not only a test_depend), a pip requirement (requirements.txt for what
runs, requirements-dev.txt for tests and tools), or, for tests, tools and Makefile recipes, an
entry of the [tools] or [view] group of tools/debian_packages.txt. Debian 12 has no rosdep:
tools/apt_packages.py installs exactly what these files say, so a dependency missing here is a
node that dies on a fresh machine with `No module named ...` or `rosrun: not found`.

Checked: Python files (*.py and extensionless scripts with a python shebang): `import`,
`importlib.import_module`, the commands given to subprocess and `shutil.which`; shell scripts and
Makefile recipes: the commands they run, `python -m MODULE` and `python -c "import ..."`;
launch and rostest files: `<node pkg=...>`, `<test pkg=...>`, `$(find PKG)`, `command=`.
"""
import ast
import importlib.util
import os
import re
import shlex
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..'))
PACKAGE = 'assembly_line_nav'
PACKAGE_XML = os.path.join(ROOT, 'package.xml')
APT_SCRIPT = os.path.join(ROOT, 'tools', 'apt_packages.py')

# Top-level Python module -> what provides it: rosdep keys or pip requirement names (any one
# of them declared is enough). A module ending in _msgs or _srvs is provided by the key of the
# same name. A module in none of these, not in the standard library and not the package's own
# is reported as unknown: add it here, then declare its provider.
MODULE_PROVIDERS = {
    'rospy': ('rospy',),
    'rospkg': ('python3-rospkg',),
    'roslib': ('roslib',),
    'roslaunch': ('roslaunch',),
    'rostest': ('rostest',),
    'rosunit': ('rosunit',),
    'rosbag': ('rosbag',),
    'rosgraph': ('rosgraph',),
    'rosparam': ('rosparam',),
    'rostopic': ('rostopic',),
    'rosnode': ('rosnode',),
    'rosservice': ('rosservice',),
    'rosmsg': ('rosmsg',),
    'genpy': ('genpy',),
    'genmsg': ('genmsg',),
    'message_filters': ('message_filters',),
    'actionlib': ('actionlib',),
    'tf2_ros': ('tf2_ros',),
    'tf2_geometry_msgs': ('tf2_geometry_msgs',),
    'tf': ('tf',),
    'diagnostic_updater': ('diagnostic_updater',),
    'catkin_pkg': ('python3-catkin-pkg', 'catkin'),
    'catkin': ('catkin',),
    'numpy': ('python3-numpy',),
    'scipy': ('python3-scipy',),
    'yaml': ('python3-yaml',),
    'serial': ('python3-serial',),
    'matplotlib': ('python3-matplotlib',),
    'lxml': ('python3-lxml',),
    'nose': ('python3-nose',),
    'setuptools': ('python3-setuptools',),
    'pip': ('python3-venv', 'python3-pip'),
    'pytest': ('pytest', 'python3-pytest'),
    'hypothesis': ('hypothesis', 'python3-hypothesis'),
    'mujoco': ('mujoco-core', 'mujoco'),
    'filterpy': ('filterpy',),
    'pymavlink': ('pymavlink',),
}
# Standard library modules that Debian ships in packages of their own.
DEBIAN_SPLIT_STDLIB = {
    'venv': ('python3-venv',),
    'ensurepip': ('python3-venv',),
    'tkinter': ('python3-tk',),
    'distutils': ('python3-distutils',),
    'lib2to3': ('python3-lib2to3',),
}

# Command-line tool -> what provides it (rosdep keys, pip names or tools/debian_packages.txt
# entries). A command that looks like a ROS tool (ros*, catkin*, rqt*, ...) and is not listed
# here is reported as unknown.
TOOL_PROVIDERS = {
    'rosrun': ('rosbash',),
    'roscd': ('rosbash',),
    'rosls': ('rosbash',),
    'rosed': ('rosbash',),
    'roscp': ('rosbash',),
    'roslaunch': ('roslaunch',),
    'roscore': ('roslaunch',),
    'rostest': ('rostest',),
    'rosbag': ('rosbag',),
    'rostopic': ('rostopic',),
    'rosparam': ('rosparam',),
    'rosnode': ('rosnode',),
    'rosservice': ('rosservice',),
    'rosmsg': ('rosmsg',),
    'rossrv': ('rosmsg',),
    'rospack': ('rospack',),
    'rosversion': ('python3-rospkg',),
    'rosdep': ('python3-rosdep',),
    'catkin_make': ('catkin',),
    'catkin_make_isolated': ('catkin',),
    'catkin_test_results': ('catkin',),
    'catkin_find': ('catkin',),
    'catkin_lint': ('catkin-lint', 'python3-catkin-lint'),
    'xacro': ('xacro',),
    'check_urdf': ('liburdfdom-tools',),
    'urdf_to_graphiz': ('liburdfdom-tools',),
    'rviz': ('rviz',),
    'ruff': ('ruff',),
    'pytest': ('pytest', 'python3-pytest'),
    'nosetests': ('python3-nose',),
    'Xvfb': ('xvfb',),
    'import': ('imagemagick',),
    'convert': ('imagemagick',),
}
ROS_LIKE_TOOL = re.compile(r'^(ros[a-z_]*|catkin[a-z_]*|rqt[a-z_]*|rviz|xacro|check_urdf'
                           r'|urdf_\w+)$')
# tools whose first plain argument is a ROS package, which must be declared too
PACKAGE_ARGUMENT_TOOLS = ('rosrun', 'roslaunch', 'rostest', 'roscd', 'rosed', 'roscp', 'rosls')
# options of those tools that take a value
OPTIONS_WITH_VALUE = ('-p', '--port', '-w', '--numworkers', '--pid', '--master-logger-level',
                      '--text', '--results-filename', '--prefix')
# shell words that run the next word as the command
WRAPPERS = ('sudo', 'env', 'exec', 'nohup', 'time', 'command', 'builtin', 'nice', 'xargs', '!',
            'then', 'do', 'else', 'elif', 'if', 'while', 'until', '{', 'MAKEVAR')
# Python functions whose first argument is a command
RUNNERS = ('run', 'Popen', 'call', 'check_call', 'check_output', 'getoutput', 'getstatusoutput',
           'system', 'popen', 'execv', 'execvp', 'execvpe', 'execl', 'execlp', 'spawnv',
           'spawnvp', 'create_subprocess_exec', 'create_subprocess_shell', 'which')

SCOPE_TEXT = {
    'run': 'an exec_depend/depend of package.xml or a requirement in requirements.txt',
    'build': 'a buildtool_depend/build_depend/depend of package.xml',
    'test': 'a depend of any type in package.xml, requirements-dev.txt, or an entry in '
            'tools/debian_packages.txt [tools]/[view]',
}
SKIP_DIRS = ('__pycache__', 'results', 'build', 'devel', 'node_modules')


def _stdlib_module_names():
    """sys.stdlib_module_names (Python 3.10+); on older interpreters (Noetic's 3.8, `make test`
    runs these tests there too) the built-in modules and the top-level modules of this
    interpreter's standard library folders, so that a module newer than it is not standard."""
    names = getattr(sys, 'stdlib_module_names', None)
    if names is not None:
        return frozenset(names)
    import pkgutil
    import sysconfig
    stdlib = sysconfig.get_paths()['stdlib']
    found = pkgutil.iter_modules([stdlib, os.path.join(stdlib, 'lib-dynload')])
    return frozenset(sys.builtin_module_names) | {m.name for m in found}


STDLIB_MODULES = _stdlib_module_names()


def _load_apt_module():
    spec = importlib.util.spec_from_file_location('apt_packages', APT_SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


APT = _load_apt_module()


def _norm(name):
    return name.lower().replace('_', '-')


# --- what is declared --------------------------------------------------------------------------

def requirement_names(path):
    """Normalised names in a pip requirements file, following -r includes."""
    names = set()
    with open(path, encoding='utf-8') as f:
        for line in f:
            line = line.split('#', 1)[0].strip()
            if line.startswith(('-r ', '--requirement ')):
                names |= requirement_names(os.path.join(os.path.dirname(path), line.split()[1]))
            elif line and not line.startswith('-'):
                m = re.match(r'[A-Za-z0-9][A-Za-z0-9._-]*', line)
                if m:
                    names.add(_norm(m.group(0)))
    return names


def declared_by_scope(root=ROOT):
    """{scope: set of normalised provider names} from package.xml, requirements and the table."""
    deps = APT.read_package_xml(os.path.join(root, 'package.xml'))
    table = APT.read_table(os.path.join(root, 'tools', 'debian_packages.txt'))
    run_reqs = requirement_names(os.path.join(root, 'requirements.txt'))
    dev_reqs = requirement_names(os.path.join(root, 'requirements-dev.txt'))
    own = {_norm(PACKAGE)}
    every_key = {_norm(k) for keys in deps.values() for k in keys}
    tool_entries = {_norm(name) for group in ('tools', 'view') for name in table.get(group, {})}
    return {
        'run': own | {_norm(k) for k in deps['exec']} | run_reqs,
        'build': own | {_norm(k) for k in deps['build']},
        'test': own | every_key | run_reqs | dev_reqs | tool_entries,
    }


def scope_of(relpath):
    """Which declared set a file may use: what runs, what builds, or tests and tools."""
    first = relpath.split('/', 1)[0]
    if relpath == 'setup.py':
        return 'build'
    if first in ('scripts', 'src', 'experiments', 'launch', 'maps', 'config'):
        return 'run'
    return 'test'


def local_modules(root=ROOT):
    """Top-level names the repository itself provides: the package and the modules of its
    script folders (experiments/run_log.py, src/assembly_line_nav/evaluation/, ...)."""
    names = {PACKAGE}
    for dirpath, dirnames, filenames in _walk(root):
        if os.path.relpath(dirpath, root).split(os.sep)[0] == 'src':
            continue
        names.update(f[:-3] for f in filenames if f.endswith('.py'))
        names.update(d for d in dirnames
                     if os.path.exists(os.path.join(dirpath, d, '__init__.py')))
    return names


# --- finding what a file uses ------------------------------------------------------------------

class Problem:
    def __init__(self, relpath, line, what, providers, scope):
        self.relpath, self.line, self.what = relpath, line, what
        self.providers, self.scope = providers, scope

    def __str__(self):
        where = f'{self.relpath}:{self.line}: {self.what}'
        if not self.providers:
            return (f'{where}: no provider known; add it to MODULE_PROVIDERS/TOOL_PROVIDERS in '
                    'test/unit/test_dependencies.py and declare that provider')
        return (f'{where}: needs {" or ".join(self.providers)}, which is not '
                f'{SCOPE_TEXT[self.scope]}')

    __repr__ = __str__


def _module_problem(relpath, line, module, declared, scope, local):
    top = module.split('.')[0]
    if top in DEBIAN_SPLIT_STDLIB:
        providers = DEBIAN_SPLIT_STDLIB[top]
    elif top in STDLIB_MODULES or top in local or top == '__future__':
        return None
    elif top in MODULE_PROVIDERS:
        providers = MODULE_PROVIDERS[top]
    elif top.endswith(('_msgs', '_srvs')):
        providers = (top,)
    else:
        providers = ()
    if any(_norm(p) in declared for p in providers):
        return None
    return Problem(relpath, line, f'import {top}', providers, scope)


def _tool_problems(relpath, line, argv, declared, scope):
    """argv: the command's words (None where not a constant)."""
    if not argv or not argv[0]:
        return []
    tool = os.path.basename(argv[0])
    problems = []
    if tool in TOOL_PROVIDERS:
        providers = TOOL_PROVIDERS[tool]
        if not any(_norm(p) in declared for p in providers):
            problems.append(Problem(relpath, line, f'runs {tool}', providers, scope))
    elif ROS_LIKE_TOOL.match(tool):
        problems.append(Problem(relpath, line, f'runs {tool}', (), scope))
    if tool in PACKAGE_ARGUMENT_TOOLS:
        args = iter(argv[1:])
        for arg in args:
            if arg is None:
                continue
            if arg in OPTIONS_WITH_VALUE:
                next(args, None)
            elif not arg.startswith('-') and ':=' not in arg:
                if re.fullmatch(r'[a-z][a-z0-9_]*', arg) and _norm(arg) not in declared:
                    problems.append(Problem(relpath, line, f'{tool} {arg}', (arg,), scope))
                break
    return problems


def _constant_prefix(node):
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.JoinedStr) and node.values and isinstance(node.values[0], ast.Constant):
        prefix = node.values[0].value
        return prefix if '.' in prefix else None
    return None


def _argv_of(node):
    if isinstance(node, (ast.List, ast.Tuple)) and node.elts:
        first = node.elts[0]
        if isinstance(first, ast.Constant) and isinstance(first.value, str):
            return [e.value if isinstance(e, ast.Constant) and isinstance(e.value, str) else None
                    for e in node.elts]
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        try:
            return shlex.split(node.value)
        except ValueError:
            return node.value.split()
    return None


def _func_name(call):
    func = call.func
    return func.attr if isinstance(func, ast.Attribute) else getattr(func, 'id', None)


def python_problems(relpath, text, declared, scope, local=frozenset()):
    """Undeclared imports and commands of one Python source text."""
    tree = ast.parse(text, filename=relpath)
    problems = []
    command_names = set()
    command_nodes = []
    nodes = list(ast.walk(tree))
    for node in nodes:
        if isinstance(node, ast.Import):
            problems += [_module_problem(relpath, node.lineno, a.name, declared, scope, local)
                         for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            problems.append(_module_problem(relpath, node.lineno, node.module, declared, scope,
                                            local))
        elif isinstance(node, ast.Call):
            name = _func_name(node)
            if name in ('import_module', '__import__') and node.args:
                module = _constant_prefix(node.args[0])
                if module:
                    problems.append(_module_problem(relpath, node.lineno, module, declared,
                                                    scope, local))
            elif name in RUNNERS:
                first = node.args[0] if node.args else next(
                    (k.value for k in node.keywords if k.arg in ('args', 'cmd')), None)
                if isinstance(first, ast.Name):
                    command_names.add(first.id)
                elif first is not None:
                    command_nodes.append(first)
    # commands built in a variable first: cmd = ['rosrun', ...]; subprocess.run(cmd)
    for node in nodes if command_names else ():
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id in command_names for t in node.targets):
            command_nodes.append(node.value)
    for node in command_nodes:
        argv = _argv_of(node)
        if argv:
            problems += _tool_problems(relpath, node.lineno, argv, declared, scope)
    return [p for p in problems if p is not None]


def _unquote(line):
    """A shell line with quoted text replaced by a placeholder word, except what runs inside
    double quotes: "$(cmd ...)" stays as $(cmd ...)."""
    out = []
    i = 0
    while i < len(line):
        c = line[i]
        if c == "'":
            end = line.find("'", i + 1)
            end = len(line) if end < 0 else end
            out.append(' Q ')
            i = end + 1
        elif c == '"':
            j = i + 1
            while j < len(line) and line[j] != '"':
                j += 2 if line[j] == '\\' else 1
            inner = line[i + 1:j]
            subs = re.findall(r'\$\(((?:[^()]|\([^()]*\))*)\)', inner)
            out.append(' Q ' + ''.join(f' $( {s} ) ' for s in subs))
            i = j + 1
        elif c == '\\' and i + 1 < len(line):
            out.append(line[i:i + 2])
            i += 2
        else:
            out.append(c)
            i += 1
    return ''.join(out)


SHELL_SEPARATORS = re.compile(r'&&|\|\||\$\(|[;|&()`]')
PYTHON_MODULE = re.compile(r'(?:\$\(PY\)|\bpython3?)\s+-m\s+([A-Za-z_][\w.]*)')
PYTHON_CODE = re.compile(r'(?:\$\(PY\)|\bpython3?)\s+-c\s+(["\'])(.*?)\1')


def _command_words(segment):
    """The command and its arguments of one simple shell command, wrappers skipped."""
    words = segment.split()
    while words:
        w = words[0]
        if w in WRAPPERS or re.match(r'^\w+=', w) or w.startswith(('-', '<', '>', '2>', '1>')):
            words.pop(0)
        elif w in ('timeout', 'taskset', 'chrt'):
            words.pop(0)
            while words and (words[0].startswith('-') or re.fullmatch(r'[\d.,x-]+[smhd]?',
                                                                      words[0])):
                words.pop(0)
        else:
            break
    return words


def shell_problems(relpath, text, declared, scope, local=frozenset(), makefile=False):
    """Undeclared tools and Python modules in a shell script (or Makefile recipes)."""
    problems = []
    lines = text.split('\n')
    logical = []                              # (first line number, joined text)
    heredoc = None
    for number, raw in enumerate(lines, 1):
        if heredoc:
            if raw.strip() == heredoc:
                heredoc = None
            continue
        if logical and logical[-1][1].endswith('\\'):
            logical[-1] = (logical[-1][0], logical[-1][1][:-1] + ' ' + raw)
        else:
            logical.append((number, raw))
        m = re.search(r'<<-?\s*[\'"]?(\w+)[\'"]?', raw.replace('<<<', ''))
        if m:
            heredoc = m.group(1)
    for number, line in logical:
        if makefile:
            if not line.startswith('\t'):
                shells = re.findall(r'\$\(shell\s+([^)]*)\)', line)
                if not shells:
                    continue
                line = ' ; '.join(shells)
            line = line.lstrip('\t').lstrip('@-+')
            line = line.replace('$(VENV)/bin/', '').replace('$(PY)', 'python3')
            line = re.sub(r'\$\([A-Z_]+\)', ' MAKEVAR ', line).replace('$$', '$')
        if line.lstrip().startswith('#'):
            continue
        for m in PYTHON_MODULE.finditer(line):
            problems.append(_module_problem(relpath, number, m.group(1), declared, scope, local))
        for m in PYTHON_CODE.finditer(line):
            try:
                found = python_problems(relpath, m.group(2), declared, scope, local)
            except SyntaxError:
                continue
            for p in found:
                p.line = number
            problems += found
        code = re.sub(r'(^|\s)#.*', '', _unquote(line))
        for segment in SHELL_SEPARATORS.split(code):
            words = _command_words(segment)
            if words and not words[0].startswith('$'):
                problems += _tool_problems(relpath, number, words, declared, scope)
    return [p for p in problems if p is not None]


def launch_problems(relpath, text, declared, scope):
    """Undeclared packages and tools in a roslaunch or rostest file."""
    text = re.sub(r'<!--.*?-->', lambda m: '\n' * m.group(0).count('\n'), text, flags=re.S)

    def line_of(pos):
        return text.count('\n', 0, pos) + 1

    problems = []
    for m in re.finditer(r'\$\(find\s+([^)\s]+)\)', text):
        if _norm(m.group(1)) not in declared:
            problems.append(Problem(relpath, line_of(m.start()), f'$(find {m.group(1)})',
                                    (m.group(1),), scope))
    for m in re.finditer(r'<(node|test)\b[^>]*?\bpkg\s*=\s*"([^"]*)"', text):
        pkg = m.group(2)
        if '$(' not in pkg and _norm(pkg) not in declared:
            problems.append(Problem(relpath, line_of(m.start()), f'<{m.group(1)} pkg="{pkg}">',
                                    (pkg,), scope))
    for m in re.finditer(r'\b(command|launch-prefix)\s*=\s*"([^"]*)"', text):
        command = re.sub(r'\$\(find\s+[^)\s]+\)', '/pkg', m.group(2))
        words = _command_words(command)
        problems += _tool_problems(relpath, line_of(m.start()), words, declared, scope)
    return problems


# --- the repository ----------------------------------------------------------------------------

def _walk(root):
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d not in SKIP_DIRS
                             and (not d.startswith('.') or d == '.ci'))
        yield dirpath, dirnames, sorted(filenames)


def _kind(path, name):
    """'python', 'shell', 'launch', 'makefile' or None."""
    if name == 'Makefile':
        return 'makefile'
    if name.endswith('.py'):
        return 'python'
    if name.endswith(('.sh', '.bash')):
        return 'shell'
    if name.endswith(('.launch', '.test')):
        return 'launch'
    if '.' in name:
        return None
    try:
        with open(path, encoding='utf-8') as f:
            first = f.readline()
    except (OSError, UnicodeDecodeError):
        return None
    if first.startswith('#!') and 'python' in first:
        return 'python'
    if first.startswith('#!') and re.search(r'\b(ba|da|z)?sh\b', first):
        return 'shell'
    return None


def repository_problems(root=ROOT):
    declared = declared_by_scope(root)
    local = local_modules(root)
    problems = []
    checked = 0
    for dirpath, _dirnames, filenames in _walk(root):
        for name in filenames:
            path = os.path.join(dirpath, name)
            kind = _kind(path, name)
            if kind is None:
                continue
            relpath = os.path.relpath(path, root).replace(os.sep, '/')
            scope = scope_of(relpath)
            with open(path, encoding='utf-8') as f:
                text = f.read()
            checked += 1
            if kind == 'python':
                problems += python_problems(relpath, text, declared[scope], scope, local)
            elif kind == 'launch':
                problems += launch_problems(relpath, text, declared[scope], scope)
            else:
                problems += shell_problems(relpath, text, declared[scope], scope, local,
                                           makefile=kind == 'makefile')
    return checked, problems


# --- tests -------------------------------------------------------------------------------------


def _declared_without(*names, scope='run'):
    return declared_by_scope()[scope] - {_norm(n) for n in names}


class TestDependencies(unittest.TestCase):
    def test_everything_used_is_declared(self):
        checked, problems = repository_problems()
        assert checked > 50, f'only {checked} files checked: is ROOT ({ROOT}) the package?'
        assert not problems, 'undeclared dependencies:\n  ' + '\n  '.join(map(str, problems))

    def test_an_undeclared_import_is_reported_with_file_and_line(self):
        source = '#!/usr/bin/env python3\nimport rospy\nfrom sensor_msgs.msg import LaserScan\n'
        problems = python_problems('scripts/fake_node', source, _declared_without('sensor_msgs'),
                                   'run')
        assert [str(p).split(': needs')[0] for p in problems] == [
            'scripts/fake_node:3: import sensor_msgs'], problems
        assert 'sensor_msgs' in str(problems[0])
        assert python_problems('scripts/fake_node', source, _declared_without(), 'run') == []

    def test_unknown_and_dynamic_imports_are_reported(self):
        source = ('import importlib\nimport json\nimport no_such_module_anywhere\n'
                  'importlib.import_module("yaml")\n')
        problems = python_problems('src/fake.py', source, _declared_without('python3-yaml'), 'run')
        text = '\n'.join(map(str, problems))
        assert 'src/fake.py:3: import no_such_module_anywhere: no provider known' in text, text
        assert 'src/fake.py:4: import yaml: needs python3-yaml' in text, text
        assert len(problems) == 2, text

    def test_a_test_depend_is_not_enough_for_a_node(self):
        declared = declared_by_scope()
        source = 'import rostest\n'
        assert python_problems('test/rostest/check_x', source, declared['test'], 'test') == []
        problems = python_problems('scripts/fake_node', source, declared['run'], 'run')
        assert len(problems) == 1 and 'exec_depend' in str(problems[0]), problems

    def test_undeclared_tools_are_reported_in_python_shell_launch_and_makefile(self):
        declared = _declared_without('rosbash', 'rviz', 'xacro', 'python3-yaml', 'python3-nose',
                                     scope='test')
        py = ('import subprocess\ncmd = ["rosrun", "rviz", "rviz"]\nsubprocess.run(cmd)\n'
              'subprocess.run(["rostopic", "echo", "/odom"])\n')
        problems = list(map(str, python_problems('test/rostest/check_x', py, declared, 'test')))
        assert any(p.startswith('test/rostest/check_x:2: runs rosrun: needs rosbash')
                   for p in problems), problems
        assert any(p.startswith('test/rostest/check_x:2: rosrun rviz') for p in problems), problems
        self.assertTrue(any(p.startswith('test/rostest/check_x:4: runs rostopic')
                            for p in problems), problems)

        sh = ('#!/bin/bash\n# rosrun in a comment is fine\necho "rosrun as text too"\n'
              'v=$(rosmsg show x) && sudo rosrun rviz rviz\ncat <<EOF\nrosrun here is text\nEOF\n')
        problems = list(map(str, shell_problems('tools/x.sh', sh, declared, 'test')))
        assert [p.split(':')[1] for p in problems] == ['4', '4', '4'], problems
        assert 'rosmsg' in problems[0] and 'rosbash' in problems[1] and 'rviz' in problems[2]

        launch = ('<launch>\n  <!-- <node pkg="ignored" type="x"/> -->\n'
                  '  <param name="d" command="$(find xacro)/xacro $(find assembly_line_nav)/a"/>\n'
                  '  <node pkg="rviz" type="rviz" name="rviz"/>\n</launch>\n')
        problems = list(map(str, launch_problems('launch/x.launch', launch, declared, 'run')))
        assert sorted(p.split(': needs')[0] for p in problems) == [
            'launch/x.launch:3: $(find xacro)', 'launch/x.launch:3: runs xacro',
            'launch/x.launch:4: <node pkg="rviz">'], problems

        make = ('lint:\n\t$(VENV)/bin/xacro a -o b\n\t$(PY) -c "import yaml, json"\n'
                'build:\n\tcd $(WS) && catkin_make -DNOSETESTS="$(PY) -m nose" \\\n\t  -DX=1\n'
                '\tcheck_urdf x | grep -v rosdep\n')
        problems = list(map(str, shell_problems('Makefile', make, declared, 'test', makefile=True)))
        self.assertEqual(sorted(p.split(': needs')[0] for p in problems), [
            'Makefile:2: runs xacro', 'Makefile:3: import yaml', 'Makefile:5: import nose'],
            problems)

    def test_every_key_has_debian_packages(self):
        for types in (APT.TYPES, ('exec',), ('build',), ('test',)):
            assert APT.apt_packages(types), types
        assert 'rviz' in APT.apt_packages(groups=('view',))
        assert 'rviz' not in APT.apt_packages()
        # a message package is its .msg files (ros-NAME) and its Python modules (python3-NAME)
        table = APT.read_table(APT.TABLE)
        for key, packages in table['keys'].items():
            if key.endswith(('_msgs', '_srvs')):
                debian = key.replace('_', '-')
                assert {f'ros-{debian}', f'python3-{debian}'} <= set(packages), (key, packages)

    def test_apt_packages_names_a_key_missing_from_the_table(self):
        with tempfile.TemporaryDirectory() as tmp:
            xml = os.path.join(tmp, 'package.xml')
            with open(xml, 'w', encoding='utf-8') as f:
                f.write('<package format="3"><name>x</name><exec_depend>rospy</exec_depend>'
                        '<exec_depend condition="$ROS_PYTHON_VERSION == 2">'
                        'python-yaml</exec_depend>'
                        '<test_depend>no_such_key</test_depend></package>')
            run = [sys.executable, APT_SCRIPT, '--package-xml', xml]
            ok = subprocess.run(run + ['--types', 'exec'], capture_output=True, text=True)
            assert (ok.returncode, ok.stdout.strip()) == (0, 'python3-rospy'), ok
            bad = subprocess.run(run, capture_output=True, text=True)
            assert bad.returncode == 1 and bad.stdout == '', bad
            assert len(bad.stderr.strip().splitlines()) == 1, bad.stderr
            assert "test key 'no_such_key'" in bad.stderr, bad.stderr

    def test_apt_packages_needs_only_the_standard_library(self):
        with open(APT_SCRIPT, encoding='utf-8') as f:
            tree = ast.parse(f.read())
        imported = {a.name.split('.')[0] for n in ast.walk(tree) if isinstance(n, ast.Import)
                    for a in n.names}
        imported |= {n.module.split('.')[0] for n in ast.walk(tree)
                     if isinstance(n, ast.ImportFrom) and n.module}
        assert imported <= STDLIB_MODULES, imported - STDLIB_MODULES


if __name__ == '__main__':
    unittest.main()
