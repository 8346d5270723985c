"""Python package setup for catkin (called through catkin_python_setup())."""
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(
    packages=['assembly_line_nav'] + [f'assembly_line_nav.{p}' for p in (
        'common', 'control', 'evaluation', 'localization', 'nodes', 'ros', 'sensing', 'sim')],
    package_dir={'': 'src'},
))
