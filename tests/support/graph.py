"""Launch_testing-style helpers for the graph tests: processes and an in-test observer node."""

import sys
import threading
import time
from collections import defaultdict

from procs import DEADLINE_S, Process

ROS2 = [sys.executable, '-m', 'ros2_lite.cli']


def launch(*args, name='launch'):
    """``ros2 launch exo_bringup exo.launch.yaml ARGS...`` (the project's own launcher)."""
    return Process(ROS2 + ['launch', 'exo_bringup', 'exo.launch.yaml', *args], name=name,
                   new_session=True)


def realtime_graph(*sim_params, controller='mfc', gait_realtime=True):
    """
    The realtime simulator (``sim_params``: its ``NAME:=VALUE`` parameters), the gait node and
    one controller process of ``controller``, as (sim, gait, controllers).
    """
    sim_args = ['--ros-args', '-p', 'mode:=realtime']
    for param in sim_params:
        sim_args += ['-p', param]
    gait_args = ['--ros-args', '-p', 'mode:=realtime'] if gait_realtime else []
    return (ros2_run('sim', 'exo_sim', 'sim_node', *sim_args),
            ros2_run('gait', 'exo_gait', 'gait_node', *gait_args),
            ros2_run('controllers', 'exo_control', 'mfanftsmc_node', '--ros-args',
                     '-p', 'mode:=realtime', '-p', f'controller:={controller}'))


def finish_graph(procs, until, timeout=120):
    """
    End a graph of ``procs`` (sim first): ``until(sim)`` runs first and returns how the
    simulator ended (its exit code); the other processes are then stopped with SIGINT. Every
    process group is killed in the end, whatever happened.

    Returns
    -------
    tuple
        (the simulator's exit code, {name: exit code} of the others).
    """
    sim, others = procs[0], procs[1:]
    try:
        code = until(sim) if until is not None else sim.wait(timeout=timeout)
        codes = {p.name: p.stop() for p in others}
    finally:
        for p in procs:
            p.kill_group()
    return code, codes


def experiment_states(tmp_path, duration, switch_at=None, controller='mfanftsmc', gains=None):
    """The /joint_states (JointState messages) of the in-process experiment's bag in tmp_path."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from exo_bag import open_bag
    from exo_control import experiment
    args = ['--controller', controller, '--duration', str(duration), '--out', str(tmp_path),
            '--quiet', '--overwrite']
    args += ['--switch-at', str(switch_at)] if switch_at is not None else ['--no-switch']
    args += ['--gains', str(gains)] if gains is not None else []
    assert experiment.main(args) == 0
    with open_bag(tmp_path / 'run.mcap') as bag:
        return [deserialize_message(m.data, JointState)
                for m in bag.messages(topics=['/joint_states'])]


def loss_table(output):
    """``{topic: (count, lost)}`` from the recorder's closing table in a process's output."""
    table = {}
    for line in output.splitlines():
        if '[recorder]: /' not in line:
            continue
        fields = line.split(']: ', 1)[1].split()
        if len(fields) == 3:
            table[fields[0]] = (int(fields[1]), fields[2])
    return table


def module_domain(config) -> int:
    """A fresh ROS domain from tests/conftest.py's allocator (for module-scoped graphs)."""
    for plugin in config.pluginmanager.get_plugins():
        allocate = getattr(plugin, 'next_domain_id', None)
        if callable(allocate):
            return allocate()
    raise RuntimeError('tests/conftest.py next_domain_id not found')


def ros2_run(name, pkg, exe, *args):
    return Process(ROS2 + ['run', pkg, exe, *args], name=name, new_session=True)


class Observer:
    """A test node on its own rclpy context (the test's ROS_DOMAIN_ID), spun in a thread."""

    def __init__(self, domain_id: int, name: str = 'test_observer'):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.messages = defaultdict(list)
        self.lock = threading.Lock()
        self._pending = []               # work for the spin thread, between two waits
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop.is_set() and self.context.ok():
            with self.lock:
                pending, self._pending = self._pending, []
            for work in pending:
                work()
            self.executor.spin_once(timeout_sec=0.05)

    def destroy_publisher(self, pub, timeout=30.0):
        """
        Destroy ``pub`` in the spin thread, between two waits, and wait until it is done.

        Destroying it from the test's thread while the executor waits on its event handlers
        races with the wait (rclpy: "cannot use Destroyable because destruction was requested")
        and kills the spin thread.
        """
        done = threading.Event()

        def work():
            self.node.destroy_publisher(pub)
            done.set()
        with self.lock:
            self._pending.append(work)
        if not done.wait(timeout):
            raise AssertionError('the observer did not destroy its publisher')

    def record(self, topic, msg_type, qos, raw=False):
        def cb(msg):
            with self.lock:
                self.messages[topic].append(msg)
        self.node.create_subscription(msg_type, topic, cb, qos, raw=raw)

    def sim_time(self, topic='/clock'):
        """The newest ``/clock`` this observer recorded (s), -1.0 before the first."""
        ns = self.sim_time_ns(topic)
        return ns / 1e9 if ns >= 0 else -1.0

    def sim_time_ns(self, topic='/clock'):
        """The newest ``/clock`` this observer recorded, in integer ns (-1 before the first).

        Exact, for comparing with times the nodes log (whole ms): a float time can be one ulp
        off the millisecond it stands for (``sec + nanosec * 1e-9`` gave 1.9300000000000002).
        """
        from exo_graph.stamps import stamp_ns_of
        clocks = self.get(topic)
        return stamp_ns_of(clocks[-1].clock) if clocks else -1

    def get(self, topic):
        with self.lock:
            return list(self.messages[topic])

    def wait_until(self, predicate, timeout=DEADLINE_S, what='condition'):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.02)
        raise AssertionError(f'timed out waiting for {what}')

    def publish(self, topic, msg, qos, subscribers=1, timeout=30.0):
        pub = self.node.create_publisher(type(msg), topic, qos)
        self.wait_until(lambda: pub.get_subscription_count() >= subscribers, timeout,
                        f'{subscribers} subscriber(s) on {topic}')
        pub.publish(msg)
        return pub

    def close(self):
        self._stop.set()
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)
