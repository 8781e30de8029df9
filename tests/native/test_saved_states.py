"""Saved states that refuse a wrong blob (issue 24), at the FMU level through fmpy.

A serialized state carries a format version, the identity of the FMU that saved it (the
native FMU's GUID; the Python FMU's model name, entry module and interface digest), its size
and CRC-32 checksums (layouts: the top of runtime/cvfmu_fmi_states.c and the comment above
``cvfmu.fmi.fmi2.SAVED_STATE_MARK``). A corrupted, truncated or foreign blob is refused with
a log line naming what is wrong, and the instance steps on from its own state:

* native FMU: fmi2DeSerializeFMUstate returns fmi2Error, nothing is made;
* Python FMU: pythonfmu turns any exception into fmi2Fatal, so cvfmu raises none:
  fmi2DeSerializeFMUstate returns fmi2OK with a refused state, and fmi2SetFMUstate of it
  returns fmi2OK, logs the refusal with status fmi2Error and changes nothing.

A Python FMU's state and a native FMU's are laid out differently (JSON values by variable
name; binary values by the C runtime's arrays): each runtime refuses the other's, naming it.
"""
import random
import re
import struct
import zlib
from collections import Counter

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error, fmi2OK

from cvfmu.fmi.fmi2 import decode_state, encode_state
from fmu_host import Host
from test_fmu_documentation import HAVE_TOOLS

N_FLIPS = 1000
OUTPUTS = ["q1", "q2", "q3", "u1", "u2", "u3", "KE", "n_steps", "n_rhs"]
#: what a restored run is compared on: a restored run restarts its integrator, which
#: evaluates f at the restored state once more (n_rhs + 1, as test_native's saved states)
MOTION = OUTPUTS[:-1]
#: what fmi2DeSerializeFMUstate returns for a refused blob, by runtime
STATUS = {"python": fmi2OK, "native": fmi2Error}
KINDS = ["python", pytest.param("native", marks=pytest.mark.skipif(
    not HAVE_TOOLS, reason="no C compiler or cmake: native FMUs cannot be built here"))]
pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def natives(native_fmu):
    """The four-bar's re-derivation as a native FMU named FourBar, and a native SliderCrank."""
    return {name: native_fmu(name) for name in ("FourBar", "SliderCrank")}


@pytest.fixture
def fmu_of(request, fmus):
    """The FMU of a runtime ("python" or "native") by name, built on first use."""
    def get(kind, name="FourBar"):
        return fmus[name] if kind == "python" else request.getfixturevalue("natives")[name]
    return get


@pytest.fixture(autouse=True)
def quiet(monkeypatch):
    """The Python FMUs' errors to the log only (a thousand refusals would fill stderr)."""
    monkeypatch.setenv("CVFMU_FMU_STDERR", "0")


def saved_blob(host):
    state = host.fmu.getFMUstate()
    blob = bytes(host.fmu.serializeFMUstate(state))
    host.fmu.freeFMUstate(state)
    return blob


def attempt(host, blob):
    """Deserialize ``blob`` and set it as a host does: (the status of
    fmi2DeSerializeFMUstate, the refusals logged with status fmi2Error)."""
    since = len(host.log)
    try:
        state = host.fmu.deSerializeFMUstate(blob)
    except FMICallException as exc:
        status = exc.status
    else:
        status = fmi2OK
        host.fmu.setFMUstate(state)
        host.fmu.freeFMUstate(state)
    return status, [m for s, m in host.log[since:] if s == fmi2Error and "refused" in m]


def assert_refused(kind, host, blob, *words):
    status, refusals = attempt(host, blob)
    assert status == STATUS[kind] and len(refusals) == 1, (status, host.log[-3:])
    for word in words:
        assert word in refusals[0], refusals[0]
    return refusals[0]


def reason(message):
    """The kind of refusal a message names (its words after "refused:", to the first bracket
    or colon)."""
    return re.split(r"[(:;]", message.split("refused: ", 1)[1])[0].strip()


def pair(path):
    """An instance and its untouched twin, one step into the run."""
    host, twin = Host(path, "host"), Host(path, "twin")
    for h in (host, twin):
        h.step(0.1)
    return host, twin


def step_both(host, twin, h=0.1, names=OUTPUTS):
    host.step(h)
    twin.step(h)
    assert host.get(*names) == twin.get(*names)


def native_reframe(blob, version=None, guid=None):
    """A native blob rebuilt from its fields (runtime/cvfmu_fmi_states.c's layout) with
    zlib's CRC-32, with another version or GUID if asked."""
    mark, v, encoding, n_id, n_payload, head_crc = struct.unpack_from("<4sHHIQI", blob)
    assert mark == b"CVFS" and head_crc == zlib.crc32(blob[:20])
    identity = blob[24:24 + n_id]
    payload = blob[24 + n_id:24 + n_id + n_payload]
    assert len(blob) == 28 + n_id + n_payload
    assert struct.unpack("<I", blob[-4:])[0] == zlib.crc32(blob[:-4])
    identity = identity if guid is None else guid.encode()
    head = struct.pack("<4sHHIQ", mark, v if version is None else version, encoding,
                       len(identity), n_payload)
    body = head + struct.pack("<I", zlib.crc32(head)) + identity + payload
    return body + struct.pack("<I", zlib.crc32(body))


@pytest.mark.parametrize("kind", KINDS)
def test_a_thousand_single_bit_flips_are_refused_and_the_instance_steps_on(fmu_of, kind):
    host, twin = pair(fmu_of(kind))
    blob = saved_blob(host)
    rng = random.Random(24)
    reasons, accepted = Counter(), []
    for i in range(N_FLIPS):
        bit = rng.randrange(8 * len(blob))
        flipped = bytearray(blob)
        flipped[bit // 8] ^= 1 << (bit % 8)
        status, refusals = attempt(host, bytes(flipped))
        if status == STATUS[kind] and len(refusals) == 1:
            reasons[reason(refusals[0])] += 1
        else:
            accepted.append(bit)
        if i % 250 == 249:  # the instance is its own, whatever it was offered
            step_both(host, twin)
    print(f"{kind}: {N_FLIPS - len(accepted)} of {N_FLIPS} flips refused: {dict(reasons)}")
    assert accepted == []
    assert sum(n for r, n in reasons.items() if r.startswith("bad checksum")) > 0.9 * N_FLIPS
    step_both(host, twin)
    # the intact blob is restored: the run goes back to 0.1 s and steps on as it did
    assert attempt(host, blob) == (fmi2OK, [])
    host.t = 0.1
    fresh = Host(fmu_of(kind), "fresh")
    fresh.step(0.1)
    step_both(host, fresh, 0.3, MOTION)
    for h in (host, twin, fresh):
        h.close()


@pytest.mark.parametrize("kind", KINDS)
def test_truncated_and_random_blobs_are_refused(fmu_of, kind):
    host, twin = pair(fmu_of(kind))
    blob = saved_blob(host)
    for n in (0, 3, 10, 23, 40, len(blob) // 2, len(blob) - 4, len(blob) - 1):
        assert_refused(kind, host, blob[:n], "truncated")
    rng = random.Random(7)
    for n in (1, 8, 100, len(blob), 4096):
        assert_refused(kind, host, rng.randbytes(n), "not a cvfmu saved state")
    assert_refused(kind, host, blob + b"\0", "corrupted")  # one byte too many
    step_both(host, twin)
    host.close()
    twin.close()


@pytest.mark.parametrize("kind", KINDS)
def test_a_fourbar_state_is_refused_by_another_fmu(fmu_of, kind):
    blob = saved_blob(pair(fmu_of(kind))[0])
    other = "Tricycle" if kind == "python" else "SliderCrank"
    host = Host(fmu_of(kind, other), "other")
    host.step(0.1)
    before = host.get("n_steps")
    message = assert_refused(kind, host, blob, "wrong FMU")
    assert ("FourBar" in message) if kind == "python" else ("GUID" in message)
    host.step(0.1)
    assert host.get("n_steps") > before
    host.close()


def test_a_python_state_of_another_build_or_version_is_refused(fmus):
    """The same model's state from a build of other code (another entry module) or of
    another format version: each refused, naming which."""
    host, twin = pair(fmus["FourBar"])
    saved = decode_state(saved_blob(host))
    identity = saved["fmu"]
    assert identity.startswith("FourBar FourBar_") and "interface:" in identity
    other_build = re.sub(r"FourBar_\w+", "FourBar_000000000000", identity)
    assert_refused("python", host, encode_state(other_build, saved["state"]), "wrong FMU",
                   "another build")
    assert_refused("python", host, encode_state(identity, saved["state"])
                   .replace(b'"cvfmu_state":1,', b'"cvfmu_state":2,'), "bad checksum")
    import cvfmu.fmi.fmi2 as binding

    version = binding.SAVED_STATE_VERSION
    try:
        binding.SAVED_STATE_VERSION = 2
        newer = encode_state(identity, saved["state"])
    finally:
        binding.SAVED_STATE_VERSION = version
    assert_refused("python", host, newer, "wrong version", "version 2", "reads version 1")
    assert_refused("python", host, b'{"values": {}, "simulation": null}', "older cvfmu")
    # the state re-encoded as it was is this FMU's own: restored
    assert attempt(host, encode_state(identity, saved["state"])) == (fmi2OK, [])
    step_both(host, twin, names=MOTION)


@pytest.mark.skipif(not HAVE_TOOLS, reason="no C compiler or cmake: native FMUs cannot be "
                    "built here")
def test_the_native_layout_is_as_documented_and_another_build_or_version_is_refused(natives):
    host, twin = pair(natives["FourBar"])
    blob = saved_blob(host)
    assert native_reframe(blob) == blob  # the documented layout; C's CRC-32 is zlib's
    guid = blob[24:24 + struct.unpack_from("<I", blob, 8)[0]].decode()
    assert guid == host.md.guid
    message = assert_refused("native", host, native_reframe(
        blob, guid="{00000000-0000-4000-8000-000000000000}"), "wrong FMU", "another build")
    assert host.md.guid in message
    assert_refused("native", host, native_reframe(blob, version=2), "wrong version",
                   "format version 2", "reads version 1")
    step_both(host, twin)
    assert attempt(host, native_reframe(blob)) == (fmi2OK, [])
    host.t = 0.1
    twin.fmu.setFMUstate(twin.fmu.deSerializeFMUstate(blob))
    twin.t = 0.1
    step_both(host, twin)


@pytest.mark.skipif(not HAVE_TOOLS, reason="no C compiler or cmake: native FMUs cannot be "
                    "built here")
def test_python_and_native_states_are_refused_by_each_other_naming_why(fmus, natives):
    """The two runtimes lay a state out differently (JSON values by variable name; binary
    values by the C runtime's arrays, a GUID per build): each refuses the other's."""
    python, python_twin = pair(fmus["FourBar"])
    native, native_twin = pair(natives["FourBar"])
    python_blob, native_blob = saved_blob(python), saved_blob(native)
    assert_refused("native", native, python_blob, "saved by a Python FMU",
                   "a native FMU restores only native saved states")
    assert_refused("python", python, native_blob, "saved by a native FMU",
                   "a Python FMU restores only Python saved states")
    step_both(python, python_twin)
    step_both(native, native_twin)


@pytest.fixture(scope="module")
def fourbar3(fmus3):
    """The built-in FourBar as an FMI 3.0 FMU (pythonfmu3 serializes through the same
    cvfmu methods)."""
    return fmus3["FourBar"]


def test_fmi3_states_refuse_flips_and_restore_their_own(fourbar3):
    import fmpy
    from fmpy.fmi3 import FMU3Slave

    md = fmpy.read_model_description(str(fourbar3))
    unzipped = fmpy.extract(str(fourbar3))
    log, refs = [], {v.name: v.valueReference for v in md.modelVariables}

    def instance(name):
        fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, instanceName=name,
                        modelIdentifier=md.coSimulation.modelIdentifier)
        fmu.instantiate(loggingOn=True, logMessage=lambda env, status, category, message:
                        log.append((status, message.decode())))
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 0.1)
        return fmu

    host, twin = instance("host"), instance("twin")
    state = host.getFMUState()
    blob = bytes(host.serializeFMUState(state))
    host.freeFMUState(state)
    rng = random.Random(3)
    for _ in range(100):
        bit = rng.randrange(8 * len(blob))
        flipped = bytearray(blob)
        flipped[bit // 8] ^= 1 << (bit % 8)
        since = len(log)
        host.setFMUState(host.deserializeFMUState(bytes(flipped)))  # fmi3OK, and logged
        assert [m for s, m in log[since:] if "saved state refused" in m and s == 3] != []
    q = [refs[n] for n in ("q1", "u1", "n_steps")]
    for fmu in (host, twin):
        fmu.doStep(0.1, 0.1)
    assert host.getFloat64(q[:2]) == twin.getFloat64(q[:2])
    host.setFMUState(host.deserializeFMUState(blob))  # its own state: restored
    host.doStep(0.1, 0.1)
    assert host.getFloat64(q[:2]) == twin.getFloat64(q[:2])
    for fmu in (host, twin):
        fmu.terminate()
        fmu.freeInstance()
