"""Where the package's files are when it runs from its source tree (a checkout in a workspace)."""
import os

#: The package's top directory (config/, urdf/, maps/, ...): three levels above this file,
#: ``src/assembly_line_nav/common/``. Nodes ask rospkg first; tools and tests use this.
SOURCE_DIR = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                           '..', '..', '..'))
