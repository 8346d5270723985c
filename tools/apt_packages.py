"""Print the Debian 12 packages that package.xml asks for: sorted, unique, space separated.

    /usr/bin/python3 tools/apt_packages.py                  build, exec, test keys + [tools]
    /usr/bin/python3 tools/apt_packages.py --types exec     only what the nodes need to run
    /usr/bin/python3 tools/apt_packages.py --group view     only the `make screenshot` extras

Each rosdep key of package.xml is looked up in tools/debian_packages.txt; a key with no entry
there is an error (exit 1, one line naming the key). Standard library only: this runs before
anything is installed.
"""
import argparse
import os
import re
import sys
import xml.etree.ElementTree as ET

HERE = os.path.dirname(os.path.abspath(__file__))
PACKAGE_XML = os.path.join(HERE, '..', 'package.xml')
TABLE = os.path.join(HERE, 'debian_packages.txt')

TYPES = ('build', 'exec', 'test', 'tools')
# package.xml tags (formats 1-3) by the depend type they belong to
TAGS = {
    'buildtool_depend': ('build',), 'buildtool_export_depend': ('build',),
    'build_depend': ('build',), 'build_export_depend': ('build',),
    'exec_depend': ('exec',), 'run_depend': ('build', 'exec'),
    'depend': ('build', 'exec'), 'test_depend': ('test',),
}
DEFAULT_GROUPS = ('keys', 'tools')


class DependencyError(Exception):
    pass


def _condition_holds(condition, env):
    """The conditions package.xml uses: `$VAR == value`, `!=`, joined by `and`/`or`."""
    if not condition:
        return True
    text = re.sub(r'\$(\w+)', lambda m: env.get(m.group(1), ''), condition)
    alternatives = re.split(r'\s+or\s+', text)
    for alt in alternatives:
        ok = True
        for part in re.split(r'\s+and\s+', alt):
            m = re.fullmatch(r'\s*(\S*)\s*(==|!=)\s*(\S*)\s*', part)
            if m is None:
                raise DependencyError(f"package.xml: condition '{condition}' not understood")
            left, op, right = m.groups()
            ok = ok and ((left == right) == (op == '=='))
        if ok:
            return True
    return False


def read_package_xml(path=PACKAGE_XML, env=None):
    """{depend type: [rosdep key, ...]} of the entries whose condition holds."""
    if env is None:
        env = {'ROS_PYTHON_VERSION': os.environ.get('ROS_PYTHON_VERSION', '3')}
    root = ET.parse(path).getroot()
    deps = {t: [] for t in TYPES if t != 'tools'}
    for element in root:
        if element.tag not in TAGS or not _condition_holds(element.get('condition'), env):
            continue
        key = (element.text or '').strip()
        for depend_type in TAGS[element.tag]:
            if key not in deps[depend_type]:
                deps[depend_type].append(key)
    return deps


def read_table(path=TABLE):
    """{group: {name: [Debian package, ...]}} from the commented line format."""
    groups = {}
    group = None
    with open(path, encoding='utf-8') as f:
        for number, line in enumerate(f, 1):
            line = line.split('#', 1)[0].strip()
            if not line:
                continue
            m = re.fullmatch(r'\[(\w+)\]', line)
            if m:
                group = groups.setdefault(m.group(1), {})
                continue
            name, *packages = line.split()
            if group is None or not packages:
                raise DependencyError(f'{path}:{number}: expected `NAME PACKAGE...` in a [group]')
            group[name] = [] if packages == ['-'] else packages
    return groups


def _shown(path):
    """The table's path as the repository names it."""
    rel = os.path.relpath(os.path.abspath(path), os.path.dirname(HERE))
    return path if rel.startswith('..') else rel


def apt_packages(types=TYPES, groups=DEFAULT_GROUPS, package_xml=PACKAGE_XML, table=TABLE):
    """The sorted Debian packages for the depend `types` whose entries are in `groups`."""
    entries = read_table(table)
    deps = read_package_xml(package_xml)
    out = set()
    for depend_type in types:
        if depend_type == 'tools':
            continue
        for key in deps[depend_type]:
            found = [g for g in entries if key in entries[g]]
            if not found:
                raise DependencyError(
                    f"package.xml {depend_type} key '{key}' has no entry in "
                    f"{_shown(table)} (add the Debian 12 package(s) it maps to)")
            if 'keys' in found and 'keys' in groups:
                out.update(entries['keys'][key])
    if 'tools' in types and 'tools' in groups:
        out.update(p for packages in entries.get('tools', {}).values() for p in packages)
    for g in groups:
        if g not in ('keys', 'tools', 'robot'):   # an optional group: all of it
            out.update(p for packages in entries.get(g, {}).values() for p in packages)
    return sorted(out)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    parser.add_argument('--types', default=','.join(TYPES),
                        help=f'comma-separated depend types out of {",".join(TYPES)} '
                             '(default: all)')
    parser.add_argument('--group', action='append', choices=('keys', 'tools', 'view'),
                        help='table groups to print (default: keys and tools; repeatable)')
    parser.add_argument('--package-xml', default=PACKAGE_XML)
    parser.add_argument('--table', default=TABLE)
    args = parser.parse_args(argv)
    types = [t for t in args.types.split(',') if t]
    bad = [t for t in types if t not in TYPES]
    if bad:
        parser.error(f'unknown depend type {bad[0]!r} (one of {", ".join(TYPES)})')
    groups = args.group or DEFAULT_GROUPS
    try:
        print(' '.join(apt_packages(types, groups, args.package_xml, args.table)))
    except (DependencyError, OSError, ET.ParseError) as exc:
        print(f'apt_packages.py: {exc}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
