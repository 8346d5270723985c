"""line_edge_recorder: logs line_edge_estimator's estimates over one experiment run.

Runs beside experiment_recorder (included by experiments/line_edge_sim.launch) and writes,
when the run ends, ``<experiment_recorder output>_line_edges.npz`` with one row per
``/line_edges`` message (EDGE_COLUMNS) for evaluation/line_edge.py.

:ROS Parameters:
    ``/experiment_recorder/output`` (str, required): the main log's path.
    No private parameters: any ``~`` parameter stops the node (exit status 2).
:ROS Subscribers:
    ``/line_edges`` (assembly_line_nav/LineEdges).
"""
import threading

import numpy as np
import rospy

from assembly_line_nav.msg import LineEdges
from assembly_line_nav.nodes.localization_recorder import log_beside_main, save_npz
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error

#: Columns of the ``edges`` array (offsets in the map line's frame, m).
EDGE_COLUMNS = ('t', 'left_offset_m', 'right_offset_m', 'left_sigma_m', 'right_sigma_m',
                'left_observations', 'right_observations', 'left_rejected', 'right_rejected',
                'line_center_x', 'line_center_y', 'line_yaw', 'left_map_m', 'right_map_m')
MAX_ROWS = 100000


def read_config(private, global_output):
    """This log's path from the main log's path; ConfigError."""
    return log_beside_main(private, global_output, '_line_edges.npz')


def edge_row(msg):
    """One EDGE_COLUMNS row of a LineEdges message (nan for a missing edge)."""
    index = {name: i for i, name in enumerate(msg.names)}

    def field(values, edge):
        i = index.get(edge)
        return float(values[i]) if i is not None else float('nan')
    row = [msg.header.stamp.to_sec()]
    for values in (msg.offset_m, msg.offset_sigma_m, msg.observations, msg.rejected):
        row += [field(values, 'left'), field(values, 'right')]
    row += [msg.line_center_x, msg.line_center_y, msg.line_yaw,
            field(msg.map_offset_m, 'left'), field(msg.map_offset_m, 'right')]
    return row


class LineEdgeRecorder:
    def __init__(self, output):
        self.output = output
        self.lock = threading.Lock()
        self.rows = []
        self.saved = False
        rospy.Subscriber('/line_edges', LineEdges, self.on_edges, queue_size=50)

    def on_edges(self, msg):
        with self.lock:
            if len(self.rows) < MAX_ROWS:
                self.rows.append(edge_row(msg))

    def save(self):
        with self.lock:
            if self.saved:
                return
            self.saved = True
            edges = np.array(self.rows, dtype=float).reshape(-1, len(EDGE_COLUMNS))
        save_npz(self.output, edges=edges, columns=np.array(EDGE_COLUMNS))


@node_main
def main():
    rospy.init_node('line_edge_recorder')
    try:
        output = read_config(ParamReader.from_ros(),
                             rospy.get_param('/experiment_recorder/output', ''))
    except ConfigError as exc:
        exit_on_config_error(exc)
    recorder = LineEdgeRecorder(output)
    rospy.on_shutdown(recorder.save)
    rospy.spin()
