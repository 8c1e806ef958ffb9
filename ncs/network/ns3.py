"""The shared network as ns-3 simulates it (`network.kind = "ns3"`, docs/network.md, "ns-3"):
the field's own simulator, stepped in lockstep with the ticks.

ns-3 comes with the optional extra `ncs[ns3]` (the `ns3` wheel, GPL-2.0-only, cppyy bindings);
it is imported only when a run builds this model, never by `import ncs`.

`network.model = "p2p"`: one full-duplex point-to-point link (PointToPointHelper) of DataRate
network.capacity and Delay network.propagation between the sensors' host and the controllers'
host, a FIFO queue disc (FifoQueueDisc, ns-3's default limit 1000 packets) in front of each
device. Every loop's channel mode is one flow: a UDP socket on each host, its own port. A packet
is a real UDP datagram whose payload is the offer's bits in whole bytes; ns-3 adds UDP 8 B,
IPv4 20 B and the point-to-point device's PPP header, 2 B (the protocol field alone). The
acknowledgement is a real empty UDP datagram the controller's socket sends back on arrival.

Lockstep (`SharedNetwork.step`): the offers of tick k are sent at k dt inside the simulator (a
send from Python between two `Simulator::Run` calls crashes ns-3, so a small C++ helper,
compiled through cppyy, schedules it), then ns-3 runs to (k+1) dt, every event at that instant
included, and the datagrams received by then are the deliveries due at tick k + 1; receive
times are recorded by the helper's C++ receive callback (ns-3 calls no Python callbacks). An
acknowledgement still on its way back is not known yet: the delivery carries `acked = None` and
a later step's `acks` says when it arrived (ncs.roles.network holds the sensor's mode meanwhile).

Time: ns-3 counts whole nanoseconds; tick k is the nanosecond nearest k dt, and a delay is the
receive time less the send time, in ns-3's nanoseconds (exact when dt and the transmission
times are whole nanoseconds, as at 64 kbit/s; otherwise within ns-3's rounding to 1 ns).
"""

from __future__ import annotations

import importlib.util
import math
from fractions import Fraction
from typing import Any

from ncs.errors import ScenarioError
from ncs.network.base import Acked, Delivered, Dropped, Offer, SharedNetwork, Time, delivery_tick
from ncs.network.link import FRAMINGS, LinkSpec

EXTRA = "pip install 'ncs[ns3]'"
NS = 10**9  # ns-3's time unit, the nanosecond
FIRST_PORT = 1024  # flow n's sockets are bound to port FIRST_PORT + n on both hosts
# the frame ns-3's p2p puts around a payload, as the built-in link's preset: the cross-validation
# (tests/test_ns3.py) holds ns-3's real headers to it
P2P_FRAMING = FRAMINGS["udp-ipv4-ppp-ns3"]

# the helper ns-3 runs the sends and receives through: one instance holds every flow's sockets
HELPER = r"""
namespace ncs_ns3 {
using namespace ns3;
// Every flow: the sensor side's socket, the controller side's, and the address of each.
class Hub {
 public:
  std::vector<uint64_t> rx_uid, ack_uid;  // a datagram's uid (ns-3 keeps it through the stack)
  std::vector<int64_t> rx_ns, ack_ns;  // when it was received, ns
  void Flow(Ptr<Socket> sensor, Ptr<Socket> controller, Address to) {
    sensor->SetRecvCallback(MakeCallback(&Hub::Acked, this));
    controller->SetRecvCallback(MakeCallback(&Hub::Received, this));
    m_sensors.push_back(sensor);
    m_to.push_back(to);
  }
  // A datagram of `bytes` payload on flow `flow`, sent now inside the simulator; its uid.
  uint64_t Send(uint32_t flow, uint32_t bytes) {
    Ptr<Packet> p = Create<Packet>(bytes);
    Simulator::ScheduleNow(&Hub::SendNow, m_sensors[flow], p, m_to[flow]);
    return p->GetUid();
  }
  void Clear() { rx_uid.clear(); rx_ns.clear(); ack_uid.clear(); ack_ns.clear(); }
 private:
  std::vector<Ptr<Socket>> m_sensors;
  std::vector<Address> m_to;
  std::map<uint64_t, uint64_t> m_ack_of;  // an acknowledgement's uid -> its datagram's
  static void SendNow(Ptr<Socket> s, Ptr<Packet> p, Address to) { s->SendTo(p, 0, to); }
  void Received(Ptr<Socket> s) {
    Address from;
    for (Ptr<Packet> p = s->RecvFrom(from); p; p = s->RecvFrom(from)) {
      rx_uid.push_back(p->GetUid());
      rx_ns.push_back(Simulator::Now().GetNanoSeconds());
      Ptr<Packet> ack = Create<Packet>(0);
      m_ack_of[ack->GetUid()] = p->GetUid();
      s->SendTo(ack, 0, from);
    }
  }
  void Acked(Ptr<Socket> s) {
    Address from;
    for (Ptr<Packet> p = s->RecvFrom(from); p; p = s->RecvFrom(from)) {
      auto found = m_ack_of.find(p->GetUid());
      ack_uid.push_back(found->second);
      ack_ns.push_back(Simulator::Now().GetNanoSeconds());
      m_ack_of.erase(found);
    }
  }
};
}
"""


def available() -> bool:
    """Whether the extra is installed (without importing it: the import takes seconds)."""
    return importlib.util.find_spec("ns") is not None and importlib.util.find_spec("cppyy") is not None


def require() -> None:
    """A ScenarioError naming the extra when it is not installed."""
    if not available():
        raise ScenarioError(f'network.kind = "ns3": ns-3 is not installed; {EXTRA} (the ns3 wheel, GPL-2.0-only, '
                            "about 520 MB), or choose another network.kind")


_loaded: Any = None


def load() -> Any:
    """ns-3's namespace, imported once per process, with the helper compiled into it."""
    global _loaded
    if _loaded is None:
        require()
        import cppyy
        from ns import ns  # the wheel's flat namespace: ns.PointToPointHelper, not ns.point_to_point
        cppyy.cppdef(HELPER)
        _loaded = ns
    return _loaded


def bps(capacity: Fraction) -> str:
    """network.capacity as ns-3's DataRate reads it: whole bit/s (ns-3 has no fractional rate)."""
    if capacity.denominator != 1:
        raise ScenarioError(f"network.capacity: ns-3 takes a whole number of bit/s, not {float(capacity):g}")
    return f"{capacity.numerator}bps"


def nanoseconds(t: Time) -> int:
    """An instant as ns-3's nearest whole nanosecond."""
    return round(t * NS)


class Ns3P2p(SharedNetwork):
    """One point-to-point link in ns-3 (module docstring); the simulator is built at the first step
    (a recording's replay asks only the airtime: no ns-3)."""

    def __init__(self, spec: LinkSpec, dt: float, seed: int) -> None:
        super().__init__(dt)
        self.spec = spec
        self._seed = seed
        self._ns: Any = None
        self._flows: dict[tuple[int, int], int] = {}  # (loop, priority) -> flow number
        self._sent: dict[int, tuple[Offer, int]] = {}  # a datagram's uid -> its offer and tick
        self._unacked: set[int] = set()  # uids delivered, their acknowledgement not yet back
        self._acks: list[Acked] = []

    def airtime(self, bits: int) -> Time:
        return self.spec.seconds(self.spec.wire_bits(bits))

    def _build(self) -> None:
        ns = load()
        ns.Simulator.Destroy()  # one simulator per process: nothing left of an earlier run
        ns.RngSeedManager.SetSeed(1)
        ns.RngSeedManager.SetRun(self._seed + 1)
        hosts = ns.NodeContainer()
        hosts.Create(2)  # 0: every loop's sensor, 1: every loop's controller
        link = ns.PointToPointHelper()
        link.SetDeviceAttribute("DataRate", ns.StringValue(bps(self.spec.capacity)))
        link.SetChannelAttribute("Delay", ns.TimeValue(ns.NanoSeconds(nanoseconds(self.spec.propagation))))
        devices = link.Install(hosts)
        ns.InternetStackHelper().Install(hosts)
        queue = ns.TrafficControlHelper()
        queue.SetRootQueueDisc("ns3::FifoQueueDisc")
        queue.Install(devices)
        addresses = ns.Ipv4AddressHelper()
        addresses.SetBase(ns.Ipv4Address("10.1.1.0"), ns.Ipv4Mask("255.255.255.0"))
        self._controller = addresses.Assign(devices).GetAddress(1)
        self._hosts = hosts
        self._udp = ns.TypeId.LookupByName("ns3::UdpSocketFactory")
        import cppyy
        self._hub = cppyy.gbl.ncs_ns3.Hub()
        self._ns = ns

    def _flow(self, offer: Offer) -> int:
        """The flow of `offer`'s loop and mode: its pair of sockets, opened the first time."""
        key = (offer.loop, offer.priority)
        if key not in self._flows:
            ns, n = self._ns, len(self._flows)
            sockets = []
            for host in (0, 1):
                s = ns.Socket.CreateSocket(self._hosts.Get(host), self._udp)
                s.Bind(ns.InetSocketAddress(ns.Ipv4Address.GetAny(), FIRST_PORT + n).ConvertTo())
                sockets.append(s)
            self._hub.Flow(sockets[0], sockets[1], ns.InetSocketAddress(self._controller, FIRST_PORT + n).ConvertTo())
            self._flows[key] = n
        return self._flows[key]

    def _accept(self, tick: int, offer: Offer) -> Dropped | None:
        uid = int(self._hub.Send(self._flow(offer), math.ceil(offer.bits / 8)))
        self._sent[uid] = (offer, tick)
        return None

    def _advance(self, before: Time) -> list[Delivered]:
        if self._ns is None:
            self._build()  # at the first step's first advance: tick 0's instant is ns-3's 0
        ns, hub = self._ns, self._hub
        ns.Simulator.Stop(ns.NanoSeconds(nanoseconds(before)) - ns.Simulator.Now())
        ns.Simulator.Run()
        ns.Simulator.Stop(ns.Seconds(0))  # then every event left at `before` (scheduled after the stop)
        ns.Simulator.Run()
        done = []
        for uid, rx in zip(list(hub.rx_uid), list(hub.rx_ns)):
            offer, sent = self._sent[int(uid)]
            arrival = self.at(sent) + Fraction(int(rx) - nanoseconds(self.at(sent)), NS)
            tick = delivery_tick(sent, arrival, self.dt)
            done.append(Delivered(offer=offer, sent=sent, tick=tick, delay=arrival - self.at(sent), acked=None))
            self._unacked.add(int(uid))
        for uid, rx in zip(list(hub.ack_uid), list(hub.ack_ns)):
            offer, sent = self._sent.pop(int(uid))
            self._unacked.discard(int(uid))
            ack = self.at(sent) + Fraction(int(rx) - nanoseconds(self.at(sent)), NS)
            self._acks.append(Acked(offer=offer, sent=sent, tick=math.ceil(ack / self.dt)))
        hub.Clear()
        return done

    def acks(self) -> tuple[Acked, ...]:
        acks, self._acks = tuple(self._acks), []
        return acks

    def close(self) -> None:
        if self._ns is not None:
            self._ns.Simulator.Destroy()
            self._ns = None
