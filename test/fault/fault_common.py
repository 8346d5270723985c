"""What the parts of the fault suite share: result tables, a private roscore, a pty device.

Nothing here imports the package's simulated devices (sim.serial_devices): the suite drives the
nodes with bytes it makes itself, so that it checks them against something they did not write.
"""

import contextlib
import errno
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import tty


class Part:
    """One part's result: rows of counts, the checks that failed, free-form notes.

    ``rows`` are dicts sharing the keys of ``columns``; a failed check is a line saying which
    count was wrong and what it should have been.
    """

    def __init__(self, title, columns):
        self.title = title
        self.columns = list(columns)
        self.rows = []
        self.failures = []
        self.notes = []
        self.seconds = 0.0
        self.cpu_seconds = 0.0

    def add_row(self, **values):
        self.rows.append(values)

    def check(self, ok, what):
        """Record ``what`` as a failure unless ``ok``; return ``ok``."""
        if not ok:
            self.failures.append(what)
        return ok

    def note(self, text):
        self.notes.append(text)

    @property
    def passed(self):
        return not self.failures

    def format(self):
        cells = [[str(c) for c in self.columns]]
        for row in self.rows:
            cells.append([_cell(row.get(c, '')) for c in self.columns])
        widths = [max(len(r[i]) for r in cells) for i in range(len(self.columns))]
        head = (f'== {self.title}: {"PASS" if self.passed else "FAIL"} '
                f'({self.seconds:.1f} s wall, {self.cpu_seconds:.1f} s CPU with children)')
        lines = [head]
        for i, r in enumerate(cells):
            lines.append('  ' + '  '.join(v.rjust(w) if i else v.ljust(w)
                                          for v, w in zip(r, widths)))
            if i == 0:
                lines.append('  ' + '  '.join('-' * w for w in widths))
        lines += [f'  note: {n}' for n in self.notes]
        lines += [f'  FAILED: {f}' for f in self.failures]
        return '\n'.join(lines)


def _cell(value):
    if isinstance(value, float):
        return f'{value:.3f}'
    return str(value)


def cpu_seconds():
    """CPU time of this process and its waited-for children (user + system), s."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class PrivateRoscore:
    """A roscore of our own on a free port, with its logs in a temporary directory.

    ``env`` is the environment for every ROS process of the suite (ROS_MASTER_URI pointing at
    it, ROS_LOG_DIR in the temporary directory, no ROS_NAMESPACE, no sim time).
    """

    def __init__(self, startup_timeout_s=30.0):
        self.port = free_port()
        self.tmp = tempfile.mkdtemp(prefix='fault_suite_')
        env = dict(os.environ)
        env.pop('ROS_NAMESPACE', None)
        env.update(ROS_MASTER_URI=f'http://127.0.0.1:{self.port}', ROS_LOG_DIR=self.tmp,
                   ROS_HOME=self.tmp, ROS_IP='127.0.0.1', PYTHONUNBUFFERED='1')
        env.pop('ROS_HOSTNAME', None)
        self.env = env
        self.uri = env['ROS_MASTER_URI']
        self.log = open(os.path.join(self.tmp, 'roscore.log'), 'w')  # noqa: SIM115
        self.proc = subprocess.Popen(['roscore', '-p', str(self.port)], env=env,
                                     stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        try:
            self._wait_until_up(startup_timeout_s)
        except BaseException:
            self.close()   # never leave a roscore behind
            raise

    def _wait_until_up(self, timeout_s):
        import rosgraph
        self.master = rosgraph.Master('/fault_suite', master_uri=self.uri)
        deadline = time.monotonic() + timeout_s
        while True:
            if self.proc.poll() is not None:
                raise RuntimeError(f'roscore exited with {self.proc.returncode}')
            with contextlib.suppress(OSError, rosgraph.MasterException):
                if self.master.is_online() and self.master.hasParam('/run_id'):
                    return   # roscore sets /run_id once it is up
            if time.monotonic() > deadline:
                raise RuntimeError(f'roscore on port {self.port} not up after {timeout_s} s')
            time.sleep(0.1)

    def set_param(self, name, value):
        self.master.setParam(name, value)

    def delete_param(self, name):
        with contextlib.suppress(Exception):
            self.master.deleteParam(name)

    def close(self):
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(10.0)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5.0)
        with contextlib.suppress(ProcessLookupError):   # rosmaster, rosout of a roscore that died
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.log.close()
        shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class PtyPort:
    """A serial device on a pseudo-terminal, reachable through a symlink (the node's ~port).

    ``write`` never blocks and never raises for a vanished reader: bytes the kernel does not
    take are dropped and counted, as a USB device's buffer overflows when nobody reads.
    ``unplug`` closes the master and removes the link; ``plug`` makes a new pty at the link.
    """

    def __init__(self, link):
        self.link = link
        self.master = None
        self.slave_name = None
        self.dropped = 0
        self.written = 0
        self.plug()

    def plug(self):
        master, slave = os.openpty()
        tty.setraw(master)
        tty.setraw(slave)
        os.set_blocking(master, False)
        self.slave_name = os.ttyname(slave)
        os.close(slave)
        tmp = f'{self.link}.tmp{os.getpid()}'
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        os.symlink(self.slave_name, tmp)
        os.replace(tmp, self.link)
        self.master = master

    @property
    def plugged(self):
        return self.master is not None

    def write(self, data):
        if self.master is None:
            self.dropped += len(data)
            return
        try:
            n = os.write(self.master, data)
        except BlockingIOError:
            n = 0
        except OSError as exc:   # EIO: nobody has the slave open
            if exc.errno not in (errno.EIO, errno.EAGAIN):
                raise
            n = 0
        self.written += n
        self.dropped += len(data) - n
        # what the node writes to the device is read and thrown away
        with contextlib.suppress(OSError):
            os.read(self.master, 4096)

    def unplug(self):
        with contextlib.suppress(OSError):
            if os.readlink(self.link) == self.slave_name:
                os.unlink(self.link)
        if self.master is not None:
            with contextlib.suppress(OSError):
                os.close(self.master)
        self.master = None

    def close(self):
        self.unplug()
