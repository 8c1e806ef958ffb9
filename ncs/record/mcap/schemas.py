"""What an ncs recording holds: its topics, their JSON Schemas (names and units as the scenario gives
them), the metadata check, and the format version (the package's docstring lists the topics)."""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from typing import Any

from ncs.paper import cite
from ncs.scenario import Scenario

FORMAT = "ncs-mcap-2"  # bump when a topic or field changes meaning (2: named fields, wall-clock log time)

_NUM = {"type": "number"}
_INT = {"type": "integer"}
_VEC = {"type": "array", "items": _NUM}
_RESERVED = {"tick", "t", "w", "u", "xhat", "received"}  # message fields a state or input name must not shadow
EVENTS = "/events"  # foxglove.Log: packets sent and delivered, guarantees broken
WALL = "/clock/wall"  # a realtime run's wall times per tick and role
INFO, WARNING = 2, 3  # foxglove.Log levels


def _schema(title: str, description: str, properties: dict[str, Any]) -> dict[str, Any]:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title,
            "description": description, "type": "object", "properties": properties,
            "required": list(properties)}


@dataclass(frozen=True)
class Fields:
    """What the messages call the state and input elements, and their units: a plot path reads
    `/plant/state.phi`. Keys are the scenario's names made safe as message-path fields."""

    state: tuple[str, ...]
    state_units: tuple[str, ...]
    inputs: tuple[str, ...]
    input_units: tuple[str, ...]

    def meta(self) -> dict[str, str]:
        return {"state": json.dumps(self.state), "state_units": json.dumps(self.state_units),
                "inputs": json.dumps(self.inputs), "input_units": json.dumps(self.input_units)}


def _keys(names: list[str]) -> tuple[str, ...]:
    """Names as message-path fields: letters, digits and _ only, none shadowing a message field, no two alike."""
    keys: list[str] = []
    for name in names:
        key = "".join(c if c.isalnum() or c == "_" else "_" for c in name) or "x"
        key = f"x_{key}" if key in _RESERVED or key[0].isdigit() else key
        while key in keys:
            key += "_"
        keys.append(key)
    return tuple(keys)


def _fmu_units(sc: Scenario) -> dict[str, str]:
    """The units an FMU's modelDescription.xml declares for its variables (by name), if any."""
    if sc.plant.fmu is None:
        return {}
    from fmpy import read_model_description  # lazy: fmpy only for FMU plants

    from ncs.plants import fmu

    md = read_model_description(str(fmu.resolve(sc.plant.fmu.path)), validate=False)
    found = {}
    for v in md.modelVariables:
        unit = getattr(v, "unit", None) or getattr(getattr(v, "declaredType", None), "unit", None)
        if unit:
            found[v.name] = str(unit)
    return found


def fields_for(sc: Scenario) -> Fields:
    """Names from plant.state_names / input_names (an FMU's: its variable names), units from
    plant.state_units / input_units (an FMU's: its model description's)."""
    p = sc.plant
    units = _fmu_units(sc)
    inputs = p.input_names or (list(p.fmu.u) if p.fmu is not None else [f"u{j + 1}" for j in range(p.m)])
    state_units = p.state_units or [units.get(v, "") for v in (p.fmu.x if p.fmu is not None else [""] * p.n)]
    input_units = p.input_units or [units.get(v, "") for v in (p.fmu.u if p.fmu is not None else [""] * p.m)]
    return Fields(_keys(p.names), tuple(state_units), _keys(inputs), tuple(input_units))


def _number(description: str, unit: str = "", kind: str | list[str] = "number") -> dict[str, Any]:
    """A number's schema, its unit (if any) at the end of its description in brackets, "[m/s]":
    standard JSON Schema keywords only (a `unit` keyword of its own fails a strict validator), and
    read back by `unit_of`."""
    return {"type": kind, "description": description + (f" [{unit}]" if unit else "")}


def unit_of(schema: dict[str, Any]) -> str:
    """The unit of a number's schema as `_number` writes it ("" for none)."""
    found = re.search(r" \[([^\[\]]+)\]$", schema.get("description", ""))
    return found.group(1) if found else ""


_T = _number("virtual time t_k", "s")


def _named(keys: tuple[str, ...], labels: list[str], units: tuple[str, ...], what: str) -> dict[str, Any]:
    return {k: _number(f"{what} {label}", u) for k, label, u in zip(keys, labels, units)}


def _object(properties: dict[str, Any], description: str) -> dict[str, Any]:
    return {"type": "object", "description": description, "properties": properties, "required": list(properties)}


_LEVELS = ("UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL")
# foxglove.Log as foxglove-sdk's schemas/jsonschema/Log.json of the SDK ncs pins (0.30) gives it,
# field for field: Foxglove's Log panel reads it. A line's tick is its `line` (the run read as a
# file, one line a tick, `file` = "tick"); its t is tick * dt, its timestamp the run's start plus t.
LOG_SCHEMA: dict[str, Any] = {
    "title": "foxglove.Log", "description": "A log message", "type": "object",
    "properties": {
        "timestamp": {"type": "object", "title": "time", "properties": {
            "sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
            "description": "Timestamp of log message"},
        "level": {"title": "foxglove.LogLevel", "description": "Log level",
                  "oneOf": [{"title": name, "const": i, "description": f"{name.capitalize()} log level"}
                            for i, name in enumerate(_LEVELS)]},
        "message": {"type": "string", "description": "Log message"},
        "name": {"type": "string", "description": "Process or node name"},
        "file": {"type": "string", "description": "Filename"},
        "line": {"type": "integer", "minimum": 0, "description": "Line number in the file"}},
    "required": ["timestamp", "level", "message", "name", "file", "line"]}
LOG_FILE = "tick"  # the `file` of every ncs log line: its `line` is the tick


def topic_schemas(sc: Scenario, fields: Fields) -> dict[str, dict[str, Any]]:
    """The JSON Schema of every topic, with the run's names and units (a disturbance in unit/s)."""
    p = sc.plant
    names = p.names
    inputs = p.input_names or list(fields.inputs)
    w_units = tuple(f"{u}/s" if u else "" for u in fields.state_units)
    mode = _object({"s": {"type": "number", "description": "the mode's coordinate s = row(P^-1) x (|s| if complex)"},
                    "s_hat": {"type": "number", "description": "the controller's estimate row(P^-1) x^(t_k+)"},
                    "J": {"type": "number", "description": f"trigger threshold J ({cite('eq:ets')})"},
                    "rho0J": {"type": "number", "description": f"rho0 J, bound on |z(t_c+)| ({cite('eq:jump-upp-suffpart')})"},
                    "bound": {"type": "number", "description": f"bound on |z| of {cite('lem:uperboundz')}"}},
                   "one channel mode at t_k, with the bounds it is held to")
    return {
        "/plant/state": _schema("ncs.PlantState", "plant output at t_k and the disturbance held over the tick", {
            "tick": _INT, "t": _T,
            **_named(fields.state, names, fields.state_units, "state"),
            "w": _object(_named(fields.state, names, w_units, "disturbance on"), "w over [t_k, t_k+1)")}),
        "/sensor/error": _schema("ncs.SensorError", "estimation error z of each channel mode at t_k (before "
                                 "receptions at t_k are known) and z(t_c+) of the receptions acknowledged", {
            "tick": _INT, "t": _NUM, "z": _VEC,
            "z_post": {"type": "array", "items": {"type": "object", "properties": {"slot": _INT, "z": _NUM}}},
            "modes": {"type": "array", "items": mode}}),
        "/sensor/packet": _schema("ncs.PacketSent", "a packet as the sensor sent it", {
            "tick": _INT, "slot": _INT, "t_s": _NUM, "bits": {"type": "string"}, "g": _INT}),
        "/channel/delivery": _schema("ncs.PacketDelivered", "a packet as the channel delivers it: bits and t_c only", {
            "tick": _INT, "slot": _INT, "tick_c": _INT, "t_c": _NUM, "bits": {"type": "string"}, "g": _INT}),
        EVENTS: LOG_SCHEMA,
        CLOSING_TOPIC: _schema("ncs.ControllerCommand", "u_k, the slots received at t_k, x^(t_k+)", {
            "tick": _INT, "t": _NUM, "u": _object(_named(fields.inputs, inputs, fields.input_units, "input"), "u_k"),
            "received": {"type": "array", "items": _INT},
            "xhat": _object(_named(fields.state, names, fields.state_units, "estimate of"), "x^(t_k+)")}),
    }


WALL_SCHEMA = _schema("ncs.WallClock", "each role's wall time publishing tick k and its lateness after t0 + k dt", {
    "tick": _INT, "t": _NUM,
    "wall": {"type": "object", "additionalProperties": _number("a role's time.time()", "s"),
             "description": "time.time() by role"},
    "lateness": {"type": "object", "additionalProperties": _number("a role's wall - (t0 + k dt)", "s"),
                 "description": "wall - (t0 + k dt) by role"}})


FRAME_TOPICS = ("/plant/state", "/sensor/error", "/sensor/packet", "/channel/delivery", "/controller/command")
TOPICS = (*FRAME_TOPICS[:-1], EVENTS, FRAME_TOPICS[-1])  # in the order a tick is written
CLOSING_TOPIC = "/controller/command"  # the last message of a tick: a tick is whole once it is read


NETWORK_QUEUE, NETWORK_PACKET, NETWORK_DROP = "/network/queue", "/network/packet", "/network/drop"
NETWORK_TOPICS = (NETWORK_QUEUE, NETWORK_PACKET, NETWORK_DROP)  # in the order a tick's are written
_FLOW = {"loop": {"type": "integer", "description": "the loop's index in the summary's loops"},
         "slot": {"type": "integer", "description": "the loop's channel mode (0: mode 1)"},
         "sent": {"type": "integer", "description": "the tick the packet was offered at"},
         "bits": {"type": "integer", "description": "payload bits offered, the mode header included"},
         "priority": {"type": "integer", "description": "the flow's priority (a CAN identifier; FIFO ignores it)"}}
NETWORK_SCHEMAS: dict[str, dict[str, Any]] = {
    NETWORK_QUEUE: _schema("ncs.NetworkQueue", "the shared network at a tick's step: packets in it and the share "
                           "of the run so far its medium spent on the loops' packets", {
        "tick": _INT, "t": _T,
        "queue": {"type": "integer", "description": "packets in the network after the tick's offers (queued, in "
                  "transmission, on the wire, or delivered at the next tick)"},
        "utilization": {"type": "number", "description": "airtime of the packets delivered so far / (tick + 1) dt"}}),
    NETWORK_PACKET: _schema("ncs.NetworkDelivery", "a packet the network delivers at tick_c = tick + 1, decided at "
                            "this tick's step: its exact delay against its flow's derived bound and its loop's gamma", {
        "tick": _INT, "t": _NUM, **_FLOW, "tick_c": {"type": "integer", "description": "the tick it is delivered at"},
        "delay": _number("from the tick it left to its arrival", "s"),
        "delay_exact": {"type": "string", "description": "the delay as an exact fraction of a second, p/q"},
        "acked": {"type": "integer", "description": "the tick its acknowledgement reaches the sensor"},
        "bound": _number("the flow's derived worst-case delay (null: none)", "s", ["number", "null"]),
        "gamma": _number("the loop's design gamma", "s")}),
    NETWORK_DROP: _schema("ncs.NetworkDrop", "a packet the network dropped at this tick", {
        "tick": _INT, "t": _NUM, **_FLOW, "reason": {"type": "string", "description": '"full buffer" or "too large"'}}),
}


def loop_prefix(loop: int) -> str:
    """Where loop `loop`'s topics are in a recording of many loops."""
    return f"/loop/{loop}"


CHECK = "ncs.check"  # SHA-256 of the metadata records before it


def metadata_hash(records: dict[str, dict[str, str]]) -> str:
    return hashlib.sha256(json.dumps([[n, sorted(v.items())] for n, v in records.items()]).encode()).hexdigest()
