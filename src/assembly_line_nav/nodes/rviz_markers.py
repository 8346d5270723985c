"""rviz markers: the moving line's outline and, at each wheel, its absolute surface velocity.

:ROS Parameters:
  ``~world_file`` (str, required): the hall description (config/worlds/*.yaml).
  ``~arrow_scale_s`` (float, 3.0): arrow length per m/s of surface velocity, s.
  ``robot_description`` (str, required, searched upwards): the URDF (wheel contact points).
:ROS Subscribers:
  ``surface_velocity`` (assembly_line_nav/SurfaceVelocityArray): per-wheel surface velocity.
:ROS Publishers:
  ``~line`` (visualization_msgs/MarkerArray, latched): line outline and direction, frame map.
  ``~surface_velocity`` (visualization_msgs/MarkerArray): one arrow per wheel in the message's
  frame (base_footprint); green off the line, orange on it, red when stale.
"""
import rospy
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from assembly_line_nav.common.line_world import WorldConfigError
from assembly_line_nav.common.robot_geometry import GeometryError, parse_urdf
from assembly_line_nav.localization.startup_files import load_world
from assembly_line_nav.msg import SurfaceVelocityArray
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.ros.params import REQUIRED, ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.visualization import line_direction_arrows, line_outline, surface_arrows

OFF_LINE = ColorRGBA(0.2, 0.8, 0.2, 1.0)
ON_LINE = ColorRGBA(1.0, 0.55, 0.0, 1.0)
STALE = ColorRGBA(0.9, 0.1, 0.1, 1.0)
LINE = ColorRGBA(0.95, 0.8, 0.1, 1.0)


def point(xy, z=0.01):
    return Point(float(xy[0]), float(xy[1]), z)


def line_markers(world):
    outline = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, ns='line', id=0)
    outline.header.frame_id = world.frame_id
    outline.scale.x = 0.04
    outline.color = LINE
    outline.pose.orientation.w = 1.0
    outline.points = [point(p) for p in line_outline(world.line)]
    markers = [outline]
    for k, (start, end) in enumerate(line_direction_arrows(world.line)):
        arrow = Marker(type=Marker.ARROW, action=Marker.ADD, ns='line_direction', id=k)
        arrow.header.frame_id = world.frame_id
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.05, 0.12, 0.12
        arrow.color = ColorRGBA(0.95, 0.8, 0.1, 0.5)
        arrow.pose.orientation.w = 1.0
        arrow.points = [point(start), point(end)]
        markers.append(arrow)
    return MarkerArray(markers=markers)


def read_config(params):
    """(world file, arrow scale s) from a ParamReader; raises ConfigError."""
    world_file = params.get('world_file', REQUIRED, str)
    scale = params.get('arrow_scale_s', 3.0, float, low=0.0, low_inclusive=False, unit='s')
    params.check_unknown()
    return world_file, scale


class RvizMarkers:
    def __init__(self, world_file, scale):
        self.world = load_world('world_file', world_file)   # ConfigError naming ~world_file
        key = rospy.search_param('robot_description')
        if key is None:
            raise GeometryError('robot_description is not set')
        self.geometry = parse_urdf(rospy.get_param(key))
        self.scale = scale
        self.index = {name: i for i, name in enumerate(self.geometry.wheel_names)}
        self.line_pub = rospy.Publisher('~line', MarkerArray, queue_size=1, latch=True)
        self.arrow_pub = rospy.Publisher('~surface_velocity', MarkerArray, queue_size=1)
        self.line_pub.publish(line_markers(self.world))
        rospy.Subscriber('surface_velocity', SurfaceVelocityArray, self.on_surface,
                         queue_size=1)

    def on_surface(self, msg):
        markers = []
        for wheel in msg.wheels:
            i = self.index.get(wheel.wheel)
            if i is None:
                continue
            contact = self.geometry.steer_axes_xy[i:i + 1]
            (start, end), = surface_arrows(contact, [[wheel.velocity.x, wheel.velocity.y]],
                                           self.scale)
            arrow = Marker(type=Marker.ARROW, action=Marker.ADD, ns='surface_velocity', id=i)
            arrow.header = msg.header
            arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.04, 0.09, 0.09
            arrow.color = STALE if wheel.stale else (ON_LINE if wheel.on_line else OFF_LINE)
            arrow.pose.orientation.w = 1.0
            arrow.points = [point(start, 0.1), point(end, 0.1)]   # at wheel-hub height
            markers.append(arrow)
        self.arrow_pub.publish(MarkerArray(markers=markers))


@node_main
def main():
    rospy.init_node('rviz_markers')
    try:
        RvizMarkers(*read_config(ParamReader.from_ros()))
    except (ConfigError, WorldConfigError, GeometryError, OSError) as exc:
        exit_on_config_error(exc)
    rospy.spin()
