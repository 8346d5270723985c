"""The unit tests (no master), a package so that they share helpers by relative import
(``from . import refusals``): nose (``catkin_add_nosetests`` runs it with ``-P``, no path
adjustment) and pytest both import these files as ``unit.<module>``."""
