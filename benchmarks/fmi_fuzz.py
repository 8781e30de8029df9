"""Random FMI call-sequence fuzzer for the native runtime (FMI 2.0 and 3.0 co-simulation).

    python -m benchmarks.fmi_fuzz --sequences N --fmi 2|3 --seed S [--workers 2] [--fmu F.fmu]

Builds FourBar natively (or takes --fmu), compiles its sources with AddressSanitizer and
UBSan, and runs each random call sequence in its own subprocess with the sanitizer runtime
preloaded. Per sequence it records the exit code or signal, a sanitizer report, a timeout,
and every call that returned OK where the FMI state machine says it must be refused (the
table REFUSED below). Not part of `make test`: it takes minutes.

Measured on the FourBar native FMU (2 workers, 20 s per sequence):
  FMI 2.0, --sequences 600 --seed 1: no crash, signal or sanitizer report; 14 timeouts, every
    one a doStep of 1e12 s (the step budget, max(max_steps, max_steps_per_second * h), grows
    with the interval: such a step runs for minutes, unsanitized too); 1 wrong OK: a state
    taken after terminate and set back makes the instance step again (fmi2Terminate,
    fmi2GetFMUstate, fmi2SetFMUstate, then fmi2DoStep and fmi2Terminate answer OK), since
    setting a state with a run puts the instance back to step complete, whatever it was.
  FMI 2.0, --sequences 400 --seed 2: no crash, signal or sanitizer report; 7 timeouts (all
    the doStep of 1e12 s); no wrong OK.
  FMI 3.0, --sequences 400 --seed 1: no crash, signal or sanitizer report; 15 timeouts, the
    same doStep of 1e12 s; no wrong OK drawn (the terminate/get/set state case above answers
    the same way by hand).
"""
import argparse
import ctypes as C
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TIMEOUT = 20.0
OK, WARNING = 0, 1

# Life-cycle phases of the model kept by the fuzzer: a phase changes only when a life-cycle
# call returns OK/warning; "unknown" after restoring an FMU state taken in another phase.
# Each rule: call -> phases in which an OK answer is wrong (the call must be refused there).
REFUSED = {
    2: {
        "setup": {"initialization", "step", "terminated"},
        "enter_init": {"initialization", "step", "terminated"},
        "exit_init": {"instantiated", "step", "terminated"},
        "do_step": {"instantiated", "initialization", "terminated"},
        "terminate": {"instantiated", "initialization", "terminated"},
        "get": {"instantiated"},
    },
    3: {
        "enter_init": {"initialization", "step", "terminated"},
        "exit_init": {"instantiated", "step", "terminated"},
        "do_step": {"instantiated", "initialization", "terminated"},
        "terminate": {"instantiated", "initialization", "terminated"},
        "get": {"instantiated"},
    },
}
# Argument rules, any phase: an OK here is wrong too.
#   set/get of a value reference the model does not have; a step size <= 0 or NaN;
#   set of a fixed parameter (or a constant/calculated one) after initialization.
LIFE_CYCLE_TARGET = {"setup": None, "enter_init": "initialization", "exit_init": "step",
                     "terminate": "terminated", "reset": "instantiated"}

SPECIAL = [0.0, -0.0, 1.0, -1.0, -5.0, 0.02, float("nan"), float("inf"), float("-inf"),
           1e300, -1e300, 1e-300, 1e12, 5e-324]


# ---------------------------------------------------------------- the FMU under test

def read_variables(folder):
    root = ET.parse(folder / "modelDescription.xml").getroot()
    token = root.get("guid") or root.get("instantiationToken")
    ident = root.find("CoSimulation").get("modelIdentifier")
    variables = []
    for v in root.iter("ScalarVariable"):  # FMI 2.0
        kind = next(iter(v)).tag
        variables.append(dict(name=v.get("name"), vr=int(v.get("valueReference")), type=kind,
                              causality=v.get("causality", "local"),
                              variability=v.get("variability", "continuous")))
    if not variables:  # FMI 3.0
        for v in root.find("ModelVariables"):
            variables.append(dict(name=v.get("name"), vr=int(v.get("valueReference")),
                                  type=v.tag, causality=v.get("causality", "local"),
                                  variability=v.get("variability", "continuous")))
    return token, ident, variables


def build(fmi, work):
    fmu = work / f"FourBar{fmi}.fmu"
    if not fmu.exists():
        env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
        cvfmu = shutil.which("cvfmu") or str(Path(sys.executable).parent / "cvfmu")
        subprocess.run([cvfmu, "build", "--native", "--fmi", str(fmi), str(REPO / "models/fourbar.py"),
                        "--name", "FourBar", "--dest", str(work / f"b{fmi}")], check=True, env=env)
        shutil.copy(next((work / f"b{fmi}").glob("*.fmu")), fmu)
    return fmu


def compile_sanitized(fmu, folder):
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    import fmpy
    headers = Path(fmpy.__file__).parent / "c-code"
    library = folder / "fuzz.so"
    sources = sorted(str(p) for p in (folder / "sources").glob("*.c"))
    subprocess.run(["gcc", "-std=c99", "-O1", "-g", "-fsanitize=address,undefined",
                    "-fno-sanitize-recover=undefined", "-ffp-contract=off", "-shared", "-fPIC",
                    f"-I{folder / 'sources'}", f"-I{headers}", *sources, "-o", str(library),
                    "-lm"], check=True)
    return library


# ---------------------------------------------------------------- random sequences

def random_value(rng):
    pick = rng.random()
    if pick < 0.35:
        return rng.uniform(-2, 2)
    if pick < 0.9:
        return rng.choice(SPECIAL)
    return rng.choice([1e308, -1e308, 1.7976931348623157e308, 2.0 ** 64, -(2.0 ** 63)])


def random_vrs(rng, variables):
    known = [v["vr"] for v in variables if v["type"] in ("Real", "Float64")]
    n = rng.choice([1, 1, 1, 2, 3])
    out = []
    for _ in range(n):
        if rng.random() < 0.15:
            out.append(rng.choice([max(v["vr"] for v in variables) + 1, 10 ** 6, 2 ** 32 - 1,
                                   len(variables) + rng.randint(0, 5)]))
        else:
            out.append(rng.choice(known))
    return out


def random_sequence(rng, variables):
    calls = []
    for _ in range(rng.randint(5, 40)):
        kind = rng.choices(
            ["setup", "enter_init", "exit_init", "terminate", "reset", "get", "set",
             "do_step", "get_state", "set_state", "free_state", "serialize", "deserialize",
             "deserialize_flipped", "status"],
            weights=[3, 6, 6, 2, 2, 10, 10, 12, 3, 3, 2, 3, 2, 3, 2])[0]
        call = {"call": kind}
        if kind in ("get", "set"):
            call["vrs"] = random_vrs(rng, variables)
            if kind == "set":
                call["values"] = [random_value(rng) for _ in call["vrs"]]
        elif kind == "do_step":
            call["t"] = rng.choice(["now", "now", "now", float("nan"), -1.0, 1e12, 0.0])
            call["h"] = rng.choice([0.01, 0.05, 0.1, 1.0, 0.0, -0.05, float("nan"), 1e12,
                                    float("inf"), 1e-12])
        elif kind == "setup":
            call["start"] = rng.choice([0.0, 0.0, -1.0, float("nan"), 1e12])
        elif kind in ("set_state", "free_state", "serialize"):
            call["slot"] = rng.randint(0, 2)
        elif kind == "deserialize_flipped":
            call["flips"] = [(rng.random(), rng.randint(0, 255)) for _ in range(rng.randint(1, 4))]
        calls.append(call)
    return calls


# ---------------------------------------------------------------- one sequence (child process)

class Binding:
    """The handful of FMI calls the fuzzer makes, the same names for 2.0 and 3.0."""

    def __init__(self, fmi, library, token, ident, folder):
        self.fmi, self.lib = fmi, C.CDLL(str(library))
        self.token, self.folder = token.encode(), folder
        self.time, self.instance = 0.0, None
        self._keep = []

    def f(self, name, restype, *argtypes):
        function = getattr(self.lib, name)
        function.restype, function.argtypes = restype, list(argtypes)
        return function

    def instantiate(self):
        P, I, D = C.c_void_p, C.c_int, C.c_double
        if self.fmi == 2:
            logger = C.CFUNCTYPE(None, P, C.c_char_p, I, C.c_char_p, C.c_char_p)(
                lambda *a: None)
            calloc = C.CFUNCTYPE(P, C.c_size_t, C.c_size_t)(("calloc", C.CDLL(None)))
            free = C.CFUNCTYPE(None, P)(("free", C.CDLL(None)))

            class Callbacks(C.Structure):
                _fields_ = [("logger", P), ("alloc", P), ("free", P), ("step", P), ("env", P)]
            cb = Callbacks(C.cast(logger, P), C.cast(calloc, P), C.cast(free, P), None, None)
            self._keep += [logger, calloc, free, cb]
            inst = self.f("fmi2Instantiate", P, C.c_char_p, I, C.c_char_p, C.c_char_p,
                          C.POINTER(Callbacks), I, I)
            uri = (self.folder / "resources").as_uri().encode()
            self.instance = inst(b"fuzz", 1, self.token, uri, C.byref(cb), 0, 0)
        else:
            logger = C.CFUNCTYPE(None, P, I, C.c_char_p, C.c_char_p)(lambda *a: None)
            self._keep.append(logger)
            inst = self.f("fmi3InstantiateCoSimulation", P, C.c_char_p, C.c_char_p, C.c_char_p,
                          C.c_bool, C.c_bool, C.c_bool, C.c_bool, P, C.c_size_t, P, P, P)
            path = (str(self.folder / "resources") + "/").encode()
            self.instance = inst(b"fuzz", self.token, path, False, False, False, False, None, 0,
                                 None, C.cast(logger, P), None)
        return self.instance is not None

    def simple(self, name2, name3):
        name = name2 if self.fmi == 2 else name3
        return self.f(name, C.c_int, C.c_void_p)(self.instance)

    def setup(self, start):
        D, I = C.c_double, C.c_int
        self.time = start
        return self.f("fmi2SetupExperiment", I, C.c_void_p, I, D, D, I, D)(
            self.instance, 0, 0.0, start, 0, 0.0)

    def enter_init(self):
        if self.fmi == 2:
            return self.simple("fmi2EnterInitializationMode", None)
        D = C.c_double
        return self.f("fmi3EnterInitializationMode", C.c_int, C.c_void_p, C.c_bool, D, D,
                      C.c_bool, D)(self.instance, False, 0.0, self.time, False, 0.0)

    def values(self, vrs, values=None):
        n = len(vrs)
        vr_array = (C.c_uint32 * n)(*vrs)
        val_array = (C.c_double * n)(*(values or [0.0] * n))
        name = {2: "fmi2%sReal", 3: "fmi3%sFloat64"}[self.fmi] % ("Set" if values else "Get")
        if self.fmi == 2:
            return self.f(name, C.c_int, C.c_void_p, C.c_void_p, C.c_size_t, C.c_void_p)(
                self.instance, vr_array, n, val_array)
        return self.f(name, C.c_int, C.c_void_p, C.c_void_p, C.c_size_t, C.c_void_p,
                      C.c_size_t)(self.instance, vr_array, n, val_array, n)

    def do_step(self, t, h):
        D = C.c_double
        t = self.time if t == "now" else t
        if self.fmi == 2:
            status = self.f("fmi2DoStep", C.c_int, C.c_void_p, D, D, C.c_int)(
                self.instance, t, h, 0)
        else:
            flags = [C.c_bool(), C.c_bool(), C.c_bool(), C.c_double()]
            status = self.f("fmi3DoStep", C.c_int, C.c_void_p, D, D, C.c_bool, C.c_void_p,
                            C.c_void_p, C.c_void_p, C.c_void_p)(
                self.instance, t, h, False, *[C.byref(x) for x in flags])
        if status <= WARNING:
            self.time = t + h
        return status

    def state_call(self, what, *args):
        names = {"get": ("fmi2GetFMUstate", "fmi3GetFMUState"),
                 "set": ("fmi2SetFMUstate", "fmi3SetFMUState"),
                 "free": ("fmi2FreeFMUstate", "fmi3FreeFMUState"),
                 "size": ("fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize"),
                 "serialize": ("fmi2SerializeFMUstate", "fmi3SerializeFMUState"),
                 "deserialize": ("fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState")}
        name = names[what][self.fmi - 2]
        function = getattr(self.lib, name)
        function.restype, function.argtypes = C.c_int, None
        return function(C.c_void_p(self.instance),
                        *[C.c_size_t(a) if isinstance(a, int) else a for a in args])

    def status(self):
        if self.fmi == 2:
            value = C.c_int()
            return self.f("fmi2GetStatus", C.c_int, C.c_void_p, C.c_int, C.c_void_p)(
                self.instance, 0, C.byref(value))  # fmi2DoStepStatus: no async step here
        # FMI 3.0 has no status query for co-simulation: fmi3SetDebugLogging stands in, a
        # call every phase must take.
        return self.f("fmi3SetDebugLogging", C.c_int, C.c_void_p, C.c_bool, C.c_size_t,
                      C.c_void_p)(self.instance, False, 0, None)

    def free(self):
        name = "fmi2FreeInstance" if self.fmi == 2 else "fmi3FreeInstance"
        self.f(name, None, C.c_void_p)(self.instance)


def run_sequence(spec):
    """Runs one sequence; prints one JSON line per call (flushed: a crash keeps what ran)."""
    folder = Path(spec["folder"])
    b = Binding(spec["fmi"], spec["library"], spec["token"], spec["ident"], folder)

    def say(**kw):
        print(json.dumps(kw), flush=True)

    if not b.instantiate():
        say(call="instantiate", status=None)
        return
    say(call="instantiate", status=OK)
    slots, blobs = [C.c_void_p() for _ in range(3)], []
    for k, call in enumerate(spec["calls"]):
        kind, status = call["call"], None
        if kind == "setup":
            status = b.setup(call["start"]) if b.fmi == 2 else None
        elif kind == "enter_init":
            status = b.enter_init()
        elif kind == "exit_init":
            status = b.simple("fmi2ExitInitializationMode", "fmi3ExitInitializationMode")
        elif kind == "terminate":
            status = b.simple("fmi2Terminate", "fmi3Terminate")
        elif kind == "reset":
            status = b.simple("fmi2Reset", "fmi3Reset")
            if status <= WARNING:
                b.time = 0.0
        elif kind == "get":
            status = b.values(call["vrs"])
        elif kind == "set":
            status = b.values(call["vrs"], call["values"])
        elif kind == "do_step":
            status = b.do_step(call["t"], call["h"])
        elif kind == "get_state":
            slot = k % 3
            status = b.state_call("get", C.byref(slots[slot]))
        elif kind == "set_state":
            status = b.state_call("set", slots[call["slot"]]) if slots[call["slot"]] else None
        elif kind == "free_state":
            status = (b.state_call("free", C.byref(slots[call["slot"]]))
                      if slots[call["slot"]] else None)
        elif kind == "serialize":
            state = slots[call["slot"]]
            if state:
                size = C.c_size_t()
                status = b.state_call("size", state, C.byref(size))
                if status <= WARNING and 0 < size.value < 1 << 24:
                    buffer = (C.c_char * size.value)()
                    status = b.state_call("serialize", state, buffer, size.value)
                    if status <= WARNING:
                        blobs.append(bytes(buffer))
        elif kind in ("deserialize", "deserialize_flipped") and blobs:
            blob = bytearray(blobs[-1])
            for where, byte in call.get("flips", []):
                blob[int(where * len(blob)) % len(blob)] = byte
            buffer = (C.c_char * len(blob)).from_buffer(blob)
            out = C.c_void_p()
            status = b.state_call("deserialize", buffer, len(blob), C.byref(out))
            if status <= WARNING and out:
                status2 = b.state_call("set", out)
                b.state_call("free", C.byref(out))
                say(call=kind, k=k, status=status, set_status=status2)
                continue
        elif kind == "status":
            status = b.status()
        say(call=kind, k=k, status=status)
    for slot in slots:
        if slot:
            b.state_call("free", C.byref(slot))
    b.free()
    say(call="free", status=OK)


# ---------------------------------------------------------------- judging (parent process)

def wrong_oks(fmi, calls, answers, variables):
    """Calls answered OK/warning that the state machine or the arguments say must be refused."""
    by_vr = {v["vr"]: v for v in variables if v["type"] in ("Real", "Float64")}
    phase, wrong = "instantiated", []
    saved = {}
    for answer in answers:
        if "k" not in answer:
            continue
        call = calls[answer["k"]]
        kind, ok = call["call"], answer["status"] is not None and answer["status"] <= WARNING
        reason = None
        if ok and phase != "unknown" and phase in REFUSED[fmi].get(kind, ()):
            reason = f"{kind} in phase {phase}"
        if ok and kind in ("get", "set") and any(vr not in by_vr for vr in call["vrs"]):
            reason = f"{kind} of unknown value reference {call['vrs']}"
        if ok and kind == "set" and phase in ("step", "terminated"):
            fixed = [by_vr[vr]["name"] for vr in call["vrs"] if vr in by_vr and not (
                by_vr[vr]["causality"] == "input"
                or by_vr[vr]["variability"] == "tunable")]
            if fixed:
                reason = f"set of {fixed} in phase {phase}"
        if ok and kind == "set" and any(by_vr.get(vr, {}).get("causality") in
                                        ("output", "calculatedParameter", "local")
                                        for vr in call["vrs"]) and phase != "unknown":
            reason = reason or f"set of a non-settable variable {call['vrs']}"
        if ok and kind == "do_step" and not (call["h"] > 0):
            reason = f"do_step with step size {call['h']}"
        if reason:
            wrong.append({"k": answer["k"], "call": call, "reason": reason})
        if ok and kind in LIFE_CYCLE_TARGET and LIFE_CYCLE_TARGET[kind]:
            phase = LIFE_CYCLE_TARGET[kind]
        if ok and kind == "get_state":
            saved[answer["k"] % 3] = phase
        if ok and kind == "set_state" and saved.get(call["slot"]) != phase:
            phase = "unknown"
        if kind.startswith("deserialize") and answer.get("set_status", 9) <= WARNING:
            phase = "unknown"
    return wrong


def run_one(job):
    fmi, seed, base, variables = job["fmi"], job["seed"], job["base"], job["variables"]
    rng = random.Random(seed)
    calls = random_sequence(rng, variables)
    spec = dict(base, calls=calls)
    preload = ":".join(subprocess.run(["gcc", f"-print-file-name={name}"], capture_output=True,
                                      text=True).stdout.strip()
                       for name in ("libasan.so", "libubsan.so"))
    env = dict(os.environ, LD_PRELOAD=preload, ASAN_OPTIONS="detect_leaks=0",
               UBSAN_OPTIONS="print_stacktrace=1")
    result = dict(seed=seed, calls=calls, returncode=None, timeout=False, sanitizer=False)
    try:
        out = subprocess.run([sys.executable, "-m", "benchmarks.fmi_fuzz", "--child",
                              json.dumps(spec)], env=env, capture_output=True, text=True,
                             timeout=TIMEOUT, cwd=str(REPO))
        result["returncode"] = out.returncode
        stdout, stderr = out.stdout, out.stderr
    except subprocess.TimeoutExpired as e:
        result["timeout"] = True
        stdout = (e.stdout or b"").decode(errors="replace") if isinstance(e.stdout, bytes) else (e.stdout or "")
        stderr = (e.stderr or b"").decode(errors="replace") if isinstance(e.stderr, bytes) else (e.stderr or "")
    result["sanitizer"] = "runtime error" in stderr or "AddressSanitizer" in stderr
    answers = [json.loads(line) for line in stdout.splitlines() if line.startswith("{")]
    result["answered"] = len(answers)
    result["ok_calls"] = sum(1 for a in answers if "k" in a and a["status"] is not None
                             and a["status"] <= WARNING)
    result["instantiated"] = bool(answers) and answers[0]["status"] == OK
    result["wrong"] = wrong_oks(fmi, calls, answers, variables)
    if result["sanitizer"] or result["returncode"] not in (0,) or result["timeout"]:
        result["stderr"] = stderr[-3000:]
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequences", type=int, default=100)
    parser.add_argument("--fmi", type=int, choices=[2, 3], default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--fmu", help="an FourBar FMU already built (default: build it)")
    parser.add_argument("--work", help="folder for the build and the report")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        run_sequence(json.loads(args.child))
        return
    work = Path(args.work or tempfile.mkdtemp(prefix="fmi_fuzz_"))
    work.mkdir(parents=True, exist_ok=True)
    fmu = Path(args.fmu) if args.fmu else build(args.fmi, work)
    folder = work / f"unzipped{args.fmi}"
    library = compile_sanitized(fmu, folder)
    token, ident, variables = read_variables(folder)
    base = dict(fmi=args.fmi, library=str(library), token=token, ident=ident,
                folder=str(folder))
    jobs = [dict(fmi=args.fmi, seed=args.seed * 1_000_003 + i, base=base, variables=variables)
            for i in range(args.sequences)]
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(args.workers) as pool:
        results = list(pool.map(run_one, jobs))
    counts = Counter()
    for r in results:
        counts["sequences"] += 1
        counts["crashes/signals"] += r["returncode"] is not None and r["returncode"] < 0
        counts["nonzero exit"] += r["returncode"] is not None and r["returncode"] > 0
        counts["sanitizer reports"] += r["sanitizer"]
        counts["timeouts"] += r["timeout"]
        counts["sequences with wrong OKs"] += bool(r["wrong"])
        counts["wrong OKs"] += len(r["wrong"])
        counts["instantiate failed"] += not r["instantiated"]
        counts["calls answered OK"] += r["ok_calls"]
    reasons = Counter(w["reason"].split(" [")[0].split(" with ")[0] for r in results
                      for w in r["wrong"])
    report = work / f"fuzz_fmi{args.fmi}_seed{args.seed}.json"
    report.write_text(json.dumps(dict(counts=counts, reasons=reasons, results=[
        r for r in results if r["wrong"] or r["sanitizer"] or r["timeout"]
        or r["returncode"] != 0]), indent=1))
    print(f"FMI {args.fmi}.0, seed {args.seed}: " + ", ".join(f"{k} {v}" for k, v in
                                                              counts.items()))
    for reason, n in reasons.most_common():
        print(f"  wrong OK: {n:4d} x {reason}")
    print(f"report: {report}")


if __name__ == "__main__":
    main()
