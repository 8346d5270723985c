"""One source per robot number: the robot description (urdf/rob_work3.urdf.xacro, the optic
sensors' fragment urdf/optic_flow_sensors.urdf.xacro it includes, and the mounts that fragment
reads, config/optic_mounts.yaml, which launch/optic_frames.launch also publishes on tf).

Every distinctive number of the description (its properties and the arguments of its module,
scanner and sensor placements, the optic mounts, with three or more significant digits and a
fractional part, such as the optic mount height 0.184 m or a steering axis at 0.368 m) must
appear nowhere else as a literal: code, configuration and launch files read it from
``robot_description`` (or tf). The generated URDF is the description itself; the parser's own
test compares against it on purpose.
"""
import os
import re
import subprocess
import unittest
import xml.etree.ElementTree as ET
from decimal import Decimal

import yaml

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..'))
XACRO = os.path.join(ROOT, 'urdf', 'rob_work3.urdf.xacro')
FRAGMENTS = (os.path.join(ROOT, 'urdf', 'optic_flow_sensors.urdf.xacro'),)
MOUNTS_YAML = os.path.join(ROOT, 'config', 'optic_mounts.yaml')
XACRO_NS = '{http://www.ros.org/wiki/xacro}'
#: files allowed to restate the description's numbers (the description's own files)
ALLOWED = {'urdf/rob_work3.urdf', 'urdf/rob_work3.urdf.xacro', 'urdf/optic_flow_sensors.urdf.xacro',
           'config/optic_mounts.yaml', 'test/unit/test_robot_geometry.py',
           'test/unit/test_robot_numbers.py'}
CHECKED_SUFFIXES = ('.py', '.yaml', '.launch', '.test', '.xml', '.bash', '.sh', '.cfg')


def distinctive(text):
    """The number in ``text`` if it is a robot number worth guarding, else None."""
    try:
        value = Decimal(text.strip()).normalize()
    except ArithmeticError:
        return None
    sign, digits, exponent = value.as_tuple()
    if exponent >= 0 or len(digits) < 3:    # integers and short values (0.5, 0.08) are common
        return None
    return abs(value)


def description_numbers(paths=(XACRO,) + FRAGMENTS, mounts_yaml=MOUNTS_YAML):
    """{number: where in the description} of the distinctive literal numbers: the xacro
    elements' attributes of ``paths`` and every number of ``mounts_yaml``."""
    out = {}
    for path in paths:
        for elem in ET.parse(path).getroot().iter():
            if not elem.tag.startswith(XACRO_NS):
                continue
            kind = elem.tag[len(XACRO_NS):]
            for attr, text in elem.attrib.items():
                if kind == 'property' and attr != 'value':
                    continue
                number = distinctive(text)
                if number is not None:
                    out.setdefault(number, f'{kind} {elem.get("name")} {attr}')
    with open(mounts_yaml, encoding='utf-8') as f:
        for where, value in _yaml_numbers(yaml.safe_load(f), os.path.basename(mounts_yaml)):
            number = distinctive(repr(value))
            if number is not None:
                out.setdefault(number, where)
    return out


def _yaml_numbers(node, where):
    """(where, number) of every int or float leaf of a loaded YAML document."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _yaml_numbers(value, f'{where} {key}')
    elif isinstance(node, list):
        for value in node:
            yield from _yaml_numbers(value, where)
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield where, node


def literal_pattern(number):
    """A regex for ``number`` written as a literal (0.184, .184, 0.1840), not inside another."""
    text = format(number, 'f')
    whole, frac = text.split('.')
    whole = '0?' if whole == '0' else re.escape(whole)
    return re.compile(rf'(?<![\w.]){whole}\.{frac}0*(?![\w.])')


def offenders(numbers, files):
    """(path, line number, number) of every literal robot number in ``files`` ({path: text})."""
    patterns = {n: literal_pattern(n) for n in numbers}
    found = []
    for path, text in sorted(files.items()):
        for lineno, line in enumerate(text.splitlines(), 1):
            for number, pattern in patterns.items():
                if pattern.search(line):
                    found.append((path, lineno, number))
    return found


def tracked_files():
    names = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    out = {}
    for name in names:
        if name in ALLOWED or name.startswith(('docs/', 'firmware/')) or name.endswith('.md'):
            continue
        path = os.path.join(ROOT, name)
        if not os.path.isfile(path):
            continue
        with open(path, 'rb') as f:
            head = f.read(200)
        is_script = '.' not in os.path.basename(name) and head.startswith(b'#!')
        if not (name.endswith(CHECKED_SUFFIXES) or is_script):
            continue
        with open(path, encoding='utf-8', errors='replace') as f:
            out[name] = f.read()
    return out


class TestRobotNumbers(unittest.TestCase):
    def test_the_description_has_guarded_numbers(self):
        numbers = description_numbers()
        self.assertIn(Decimal('0.184'), numbers)     # optic mount height (and wheel y)
        self.assertIn(Decimal('0.368'), numbers)     # steering axes x
        self.assertIn(Decimal('0.515'), numbers)     # optic mounts x (config/optic_mounts.yaml)
        self.assertNotIn(Decimal('0.08'), numbers)   # too common to guard

    def test_a_restated_number_is_found(self):
        numbers = {Decimal('0.184')}
        files = {'a.py': 'h = 0.184\nx = 10.184\ny = 0.1845\n', 'b.yaml': 'mount: .1840  # m\n'}
        self.assertEqual(offenders(numbers, files), [('a.py', 1, Decimal('0.184')),
                                                     ('b.yaml', 1, Decimal('0.184'))])

    def test_no_robot_number_outside_the_description(self):
        found = offenders(description_numbers(), tracked_files())
        self.assertEqual(found, [], 'robot numbers restated outside the robot description '
                         '(read them from robot_description):\n'
                         + '\n'.join(f'{p}:{n}: {v}' for p, n, v in found))


if __name__ == '__main__':
    unittest.main()
