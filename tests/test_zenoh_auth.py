"""Seals: keyed BLAKE2b as docs/distributed.md says, and open() takes only the rightful, newer messages."""

from __future__ import annotations

import hashlib
import hmac

from ncs.transport import codec
from ncs.transport import zenoh as zt

SECRET = bytes(range(32))
RUN = "run-auth"
KEY = zt.key(RUN, "plant", "frame")


def test_a_seal_is_the_keyed_blake2b_of_the_members_key_for_the_key_expression() -> None:
    sealed = zt.Auth(SECRET, RUN, "plant").seal(KEY, b"body")
    member = hmac.digest(SECRET, f"ncs/{RUN}/plant".encode(), "sha256")
    key = hmac.digest(member, KEY.encode(), "sha256")
    mac = hashlib.blake2b(sealed[:-zt.MAC_SIZE], key=key, digest_size=zt.MAC_SIZE).digest()
    assert sealed == b"body" + sealed[4:-zt.MAC_SIZE] + mac
    assert sealed[4] == zt.MEMBERS.index("plant")


def test_open_drops_forged_replayed_and_spoken_for_another() -> None:
    plant, sensor, channel = (zt.Auth(SECRET, RUN, m) for m in ("plant", "sensor", "channel"))
    drops = zt.Drops()
    first, second = plant.seal(KEY, b"one"), plant.seal(KEY, b"two")
    assert sensor.open(KEY, second, drops) == b"two"
    assert sensor.open(KEY, first, drops) is None  # older than one already seen
    assert sensor.open(KEY, second, drops) is None
    changed = bytearray(plant.seal(KEY, b"three"))
    changed[0] ^= 1
    assert sensor.open(KEY, bytes(changed), drops) is None
    assert sensor.open(KEY, channel.seal(KEY, b"as the plant"), drops) is None
    assert sensor.open(KEY, zt.Auth(bytes(32), RUN, "plant").seal(KEY, b"other secret"), drops) is None
    assert sensor.open(KEY, b"short", drops) is None
    assert drops.as_dict() == {**dict.fromkeys(zt.Drops.REASONS, 0), "replayed": 2, "forged": 4}
    stop = codec.encode_stop(codec.run_tag(RUN))
    assert sensor.open(KEY, zt.Auth(SECRET, RUN, "launcher").seal(KEY, stop), drops) == stop
    assert sensor.open(KEY, sensor.seal(KEY, stop), drops) == stop  # its own waker
