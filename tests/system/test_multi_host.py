"""Two "hosts" on one machine: the multi-host settings of docs/container.md, tested as used.

Each host is a network namespace with its own ``/dev/shm`` (a mount namespace with a private
tmpfs, as a second machine has: Fast DDS's shared memory cannot carry anything between them), held
open by a sleeping process; a veth pair joins the two with 10.231.0.1/30 and 10.231.0.2/30. The
addresses exist only inside the namespaces, neither end is joined to any other interface, and the
kernel removes the pair with the namespaces when their processes end -- also when this test fails
or is killed (every process here dies with its parent, ``PR_SET_PDEATHSIG``). Inside them, and only
there, DDS leaves loopback: that is what the test is for.

Host A runs ``planner_node`` and the checking client ``docker/check_client.py`` (waypoints in, the
arm at the last waypoint out, as ``make container-test`` uses it); host B runs ``bridge_node``. A
firewall in each namespace lets through UDP only to the ports docs/container.md names, and counts
what it drops. Discovery is either by static peers (``ROS_STATIC_PEERS`` with discovery range
``LOCALHOST``) or by multicast (``SUBNET``, a multicast route on the veth).
"""

import ctypes
import json
import os
import shutil
import signal
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

REPOSITORY = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
ADDRESSES = ('10.231.0.1', '10.231.0.2')
PREFIX = 30
SAMPLE_PERIOD = 0.02
# docs/container.md: discovery and data use 7400 + 250 * domain ... + 249; the node graph
# (rmw_fastrtps's ros_discovery_info reader, one "unique network flow" port per process) 7000 on.
GRAPH_PORTS = (7000, 7099)
TIMEOUT = 120.0  # s for the whole check on a loaded machine
# Any domain: nothing outside the two namespaces can hear it.
DOMAIN_ID = 17
PR_SET_PDEATHSIG = 1


def die_with_parent():
    """In the child before exec: SIGKILL it when this test's process dies."""
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def domain_ports(domain_id):
    low = 7400 + 250 * domain_id
    return low, low + 249


class Host:
    """A network namespace with a private /dev/shm, held open by a sleeping process."""

    HOLD = (
        "mount -t tmpfs -o size=256m tmpfs /dev/shm && ip link set lo up && echo ready && "
        "exec sleep 600"
    )

    def __init__(self, name):
        self.name = name
        self.processes = []
        self.holder = subprocess.Popen(
            ['unshare', '--net', '--mount', '--propagation', 'private', 'sh', '-c', self.HOLD],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=die_with_parent,
        )
        if self.holder.stdout.readline().strip() != 'ready':
            self.holder.wait(timeout=10)
            raise OSError(f"cannot make host {name}: {self.holder.stderr.read().strip()}")

    @property
    def pid(self):
        return self.holder.pid

    def command(self, args):
        return ['nsenter', '--target', str(self.pid), '--net', '--mount', '--', *args]

    def run(self, *args):
        """Run a command in the namespace; raise with its output when it fails."""
        run = subprocess.run(self.command(args), capture_output=True, text=True, timeout=30)
        if run.returncode != 0:
            raise OSError(f"{self.name}: {' '.join(args)}: {run.stderr.strip()}")
        return run.stdout

    def start(self, args, env, log):
        process = subprocess.Popen(
            self.command(args),
            env=env,
            stdout=open(log, 'w'),  # noqa: SIM115 - the child owns it; closed with the process
            stderr=subprocess.STDOUT,
            preexec_fn=die_with_parent,
        )
        self.processes.append(process)
        return process

    def close(self):
        for process in self.processes:
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process in self.processes:
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        self.holder.kill()
        self.holder.wait()


def veth_statistics(host, interface):
    (link,) = json.loads(host.run('ip', '-s', '-j', 'link', 'show', 'dev', interface))
    return link['stats64']


def firewall(host, interface, port_ranges):
    """Accept UDP on ``interface`` only to ``port_ranges``; drop (and count) all other UDP."""
    for low, high in port_ranges:
        host.run(
            'iptables', '-A', 'INPUT', '-i', interface, '-p', 'udp', '--dport', f'{low}:{high}',
            '-j', 'ACCEPT',
        )  # fmt: skip
    host.run('iptables', '-A', 'INPUT', '-i', interface, '-p', 'udp', '-j', 'DROP')


def dropped_packets(host):
    rules = host.run('iptables', '-L', 'INPUT', '-v', '-x', '-n').splitlines()
    (drop,) = [line for line in rules if ' DROP ' in line]
    return int(drop.split()[0])


@pytest.fixture
def hosts():
    """Hosts A and B joined by a veth pair, or a skip saying why they cannot be made."""
    missing = [tool for tool in ('ip', 'unshare', 'nsenter') if shutil.which(tool) is None]
    if os.geteuid() != 0 or missing:
        pytest.skip(f"network namespaces need root and ip, unshare, nsenter (missing {missing})")
    made = []
    try:
        for name in ('A', 'B'):
            made.append(Host(name))
    except OSError as error:
        for host in made:
            host.close()
        pytest.skip(f"network namespaces cannot be made here: {error}")
    a, b = made
    tag = os.getpid() % 100_000
    interfaces = (f'ffa{tag}', f'ffb{tag}')
    try:
        subprocess.run(
            ['ip', 'link', 'add', interfaces[0], 'netns', str(a.pid), 'type', 'veth', 'peer',
             'name', interfaces[1], 'netns', str(b.pid)],
            check=True, capture_output=True, text=True,
        )  # fmt: skip
        for host, interface, address in zip(made, interfaces, ADDRESSES):
            host.interface, host.address = interface, address
            host.run('ip', 'addr', 'add', f'{address}/{PREFIX}', 'dev', interface)
            host.run('ip', 'link', 'set', interface, 'up')
            # SUBNET discovery multicasts to 239.255.0.1: route it over the veth.
            host.run('ip', 'route', 'add', '224.0.0.0/4', 'dev', interface)
        yield a, b
    finally:
        for host in made:
            host.close()


def ros_env(range_, static_peer, domain_id):
    """The environment of a ROS process on one host: exactly what docs/container.md says."""
    env = {
        key: value
        for key, value in os.environ.items()
        if not key.startswith(('ROS_', 'RMW_', 'FASTDDS_', 'FASTRTPS_'))
    }
    env.update(
        ROS_DOMAIN_ID=str(domain_id),
        RMW_IMPLEMENTATION='rmw_fastrtps_cpp',
        ROS_AUTOMATIC_DISCOVERY_RANGE=range_,
        ROS_STATIC_PEERS=static_peer,
    )
    return env


GRAPH_PROBE = r'''
import sys, time, rclpy
rclpy.init()
node = rclpy.create_node('graph_probe')
deadline = time.monotonic() + 60
while time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
    names = node.get_node_names_and_namespaces()
    if ('fivebfive_sim_bridge', '/') in names:
        print('graph', sorted(names))
        sys.exit(0)
print('graph lacks the bridge:', sorted(names))
sys.exit(1)
'''


@pytest.mark.parametrize('discovery', ['static peers', 'subnet multicast'])
def test_planner_and_bridge_on_two_hosts(hosts, tmp_path, discovery):
    a, b = hosts
    domain_id = DOMAIN_ID
    if discovery == 'static peers':
        env_a = ros_env('LOCALHOST', b.address, domain_id)
        env_b = ros_env('LOCALHOST', a.address, domain_id)
    else:
        env_a = env_b = ros_env('SUBNET', '', domain_id)
    ports = [domain_ports(domain_id), GRAPH_PORTS]
    has_firewall = shutil.which('iptables') is not None
    if has_firewall:
        for host in hosts:
            firewall(host, host.interface, ports)
    else:
        warnings.warn(
            "no iptables: the ports docs/container.md names are not checked", stacklevel=1
        )
    logs = {name: tmp_path / f'{name}.log' for name in ('planner', 'bridge', 'client', 'graph')}
    a.start(
        # The bridge is faster than real time (6 simulated s per s: the 6 s plan takes 1 s):
        # both nodes on its simulated clock.
        [
            str(BIN / 'planner_node'),
            '--ros-args',
            '-p',
            f'sample_period:={SAMPLE_PERIOD}',
            '-p',
            'use_sim_time:=true',
        ],
        env_a,
        logs['planner'],
    )
    b.start(
        [
            str(BIN / 'bridge_node'),
            '--ros-args',
            '-p',
            'real_time_factor:=6.0',
            '-p',
            'publish_clock:=true',
        ],
        env_b,
        logs['bridge'],
    )
    client = a.start(
        [
            sys.executable,
            str(REPOSITORY / 'docker' / 'check_client.py'),
            '--sample-period',
            str(SAMPLE_PERIOD),
        ],
        env_a,
        logs['client'],
    )
    # The graph probe looks for the bridge meanwhile (it waits for it to appear).
    graph = a.start([sys.executable, '-c', GRAPH_PROBE], env_a, logs['graph'])
    try:
        client.wait(timeout=TIMEOUT)
        graph.wait(timeout=60)
    except subprocess.TimeoutExpired:
        pass  # reported below, with every log
    finally:
        received = veth_statistics(b, b.interface)['rx']['bytes']
        dropped = [dropped_packets(host) for host in hosts] if has_firewall else [0, 0]
        a.close()
        b.close()
    printed = {name: log.read_text() if log.exists() else '' for name, log in logs.items()}
    report = '\n'.join(f"--- {name}:\n{text}" for name, text in printed.items())
    assert client.returncode == 0, report
    assert 'ok  joint_states reached the last waypoint' in printed['client'], report
    assert graph.returncode == 0, report
    # The plan crossed the veth as UDP (each host has its own /dev/shm): at least its positions,
    # velocities and accelerations, 5 joints x 8 bytes each per point, reached host B.
    points = int(printed['client'].split('planned_trajectory: ')[1].split(' points')[0])
    assert received > points * 3 * 5 * 8, (received, points)
    # Nothing needed a port outside the documented ones.
    assert dropped == [0, 0], (dropped, report)
