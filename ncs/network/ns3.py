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
`network.model = "wifi"`: 802.11a ad hoc, a pair of nodes per loop (`Ns3Wifi`).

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
from dataclasses import dataclass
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


# 802.11a's OFDM data rates (bit/s), the rates network.capacity may name on model = "wifi"
WIFI_RATES = tuple(r * 10**6 for r in (6, 9, 12, 18, 24, 36, 48, 54))
# what 802.11 adds to an IP datagram: MAC header 24 B, LLC/SNAP 8 B, FCS 4 B (ns-3's WifiMacHeader
# of a data frame, LlcSnapHeader, the trailer); the PHY preamble and the MAC's ACK are time, not bits
WIFI_FRAMING = (8 + 20 + 24 + 8 + 4) * 8
WIFI_ANALYSIS = "802.11 DCF (CSMA/CA), simulated by ns-3: no derived bound"
WIFI_SPACING = 1.0  # m between neighbouring nodes on the line every loop's pair stands on


@dataclass(frozen=True)
class Ends:
    """Where a loop's flows run: its sensor's node, its controller's node and that node's address."""

    sensor: Any
    controller: Any
    address: Any


class Simulated(SharedNetwork):
    """A network in ns-3 (module docstring): the simulator is built at the first step (a
    recording's replay asks only the airtime: no ns-3); subclasses build the topology."""

    def __init__(self, spec: LinkSpec, dt: float, seed: int, loops: int) -> None:
        super().__init__(dt)
        self.spec = spec
        self._seed = seed
        self._loops = loops
        self._ns: Any = None
        self._flows: dict[tuple[int, int], int] = {}  # (loop, priority) -> flow number
        self._sent: dict[int, tuple[Offer, int]] = {}  # a datagram's uid -> its offer and tick
        self._acks: list[Acked] = []

    def airtime(self, bits: int) -> Time:
        return self.spec.seconds(self.spec.wire_bits(bits))

    def _build(self) -> None:
        ns = load()
        ns.Simulator.Destroy()  # one simulator per process: nothing left of an earlier run
        ns.RngSeedManager.SetSeed(1)
        ns.RngSeedManager.SetRun(self._seed + 1)
        self._ends = self._topology(ns)
        self._udp = ns.TypeId.LookupByName("ns3::UdpSocketFactory")
        import cppyy
        self._hub = cppyy.gbl.ncs_ns3.Hub()
        self._ns = ns

    def _topology(self, ns: Any) -> list[Ends]:
        """The nodes, devices and addresses of the network; each loop's ends."""
        raise NotImplementedError

    def _flow(self, offer: Offer) -> int:
        """The flow of `offer`'s loop and mode: its pair of sockets, opened the first time."""
        key = (offer.loop, offer.priority)
        if key not in self._flows:
            ns, n = self._ns, len(self._flows)
            sockets = []
            ends = self._ends[offer.loop]
            for node in (ends.sensor, ends.controller):
                s = ns.Socket.CreateSocket(node, self._udp)
                s.Bind(ns.InetSocketAddress(ns.Ipv4Address.GetAny(), FIRST_PORT + n).ConvertTo())
                sockets.append(s)
            self._hub.Flow(sockets[0], sockets[1], ns.InetSocketAddress(ends.address, FIRST_PORT + n).ConvertTo())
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
            arrival = self._instant(sent, int(rx))
            done.append(Delivered(offer=offer, sent=sent, tick=delivery_tick(sent, arrival, self.dt),
                                  delay=arrival - self.at(sent), acked=None))
        for uid, rx in zip(list(hub.ack_uid), list(hub.ack_ns)):
            offer, sent = self._sent.pop(int(uid))
            self._acks.append(Acked(offer=offer, sent=sent, tick=math.ceil(self._instant(sent, int(rx)) / self.dt)))
        hub.Clear()
        return done

    def _instant(self, sent: int, ns_time: int) -> Time:
        """ns-3's instant `ns_time` (ns) of a datagram sent at tick `sent`: the tick's exact instant plus
        the nanoseconds ns-3 counted since it sent the datagram (module docstring, "Time")."""
        return self.at(sent) + Fraction(ns_time - nanoseconds(self.at(sent)), NS)

    def acks(self) -> tuple[Acked, ...]:
        acks, self._acks = tuple(self._acks), []
        return acks

    def close(self) -> None:
        if self._ns is not None:
            self._ns.Simulator.Destroy()
            self._ns = None


class Ns3P2p(Simulated):
    """model = "p2p": one point-to-point link with a FIFO queue disc; every loop's sensor on one
    host, its controller on the other (module docstring)."""

    def _topology(self, ns: Any) -> list[Ends]:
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
        controller = addresses.Assign(devices).GetAddress(1)
        self._keep = hosts
        return [Ends(hosts.Get(0), hosts.Get(1), controller)] * self._loops


class Ns3Wifi(Simulated):
    """model = "wifi": 802.11a ad hoc at the constant data rate network.capacity (ns-3's
    ConstantRateWifiManager; control frames at the same rate), ns-3's default YANS channel (log-distance
    loss, constant-speed delay); loop i's sensor and controller are nodes 2i and 2i + 1, WIFI_SPACING
    apart on a line. Neighbour caches are filled before the run: with ARP left to run, whole
    flows of nodes that start together vanished."""

    def _topology(self, ns: Any) -> list[Ends]:
        nodes = ns.NodeContainer()
        nodes.Create(2 * self._loops)
        wifi = ns.WifiHelper()
        wifi.SetStandard(ns.WIFI_STANDARD_80211a)
        mode = ns.StringValue(f"OfdmRate{self.spec.capacity.numerator // 10**6}Mbps")
        wifi.SetRemoteStationManager("ns3::ConstantRateWifiManager", "DataMode", mode, "ControlMode", mode)
        phy = ns.YansWifiPhyHelper()
        phy.SetChannel(ns.YansWifiChannelHelper.Default().Create())
        mac = ns.WifiMacHelper()
        mac.SetType("ns3::AdhocWifiMac")
        devices = wifi.Install(phy, mac, nodes)
        places = ns.ListPositionAllocator()
        for n in range(2 * self._loops):
            places.Add(ns.Vector(WIFI_SPACING * n, 0.0, 0.0))
        mobility = ns.MobilityHelper()
        mobility.SetPositionAllocator(places)
        mobility.SetMobilityModel("ns3::ConstantPositionMobilityModel")
        mobility.Install(nodes)
        ns.InternetStackHelper().Install(nodes)
        addresses = ns.Ipv4AddressHelper()
        addresses.SetBase(ns.Ipv4Address("10.1.0.0"), ns.Ipv4Mask("255.255.0.0"))
        assigned = addresses.Assign(devices)
        ns.NeighborCacheHelper().PopulateNeighborCache()
        self._keep = nodes
        return [Ends(nodes.Get(2 * i), nodes.Get(2 * i + 1), assigned.GetAddress(2 * i + 1)) for i in range(self._loops)]


def wifi_rate(capacity: Fraction) -> None:
    """A ScenarioError unless network.capacity is one of 802.11a's data rates."""
    if capacity not in WIFI_RATES:
        rates = ", ".join(str(r) for r in WIFI_RATES)
        raise ScenarioError(f'network.capacity: model = "wifi" (802.11a) sends at one of its data rates, {rates} '
                            f"bit/s, not {float(capacity):g}")
