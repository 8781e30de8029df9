"""How far apart the native FMU's builds are: FMI 3.0 against FMI 2.0, the win64 DLL under
Wine against the linux64 binary, a plain compile of the shipped sources against the shipped
binary, the four-bar chain in ecos (FMI 3.0) and as an fmucontainer container against the
chain in fmpy (the numbers docs/native.md and docs/hosts.md quote; the tests hold the bounds).

    .venv/bin/python -m benchmarks.native_platforms

Prints, for each comparison, the largest difference of each output over the run relative to
that output's largest magnitude, and whether the step counts are equal. The Windows part runs
where MinGW-w64 and Wine are installed, and says so where they are not.
"""
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description, simulate_fmu

ROOT = Path(__file__).resolve().parent.parent
MODELS = {"FourBar": (ROOT / "models" / "fourbar.py", "FourBar", 100.0, 0.1, {}),
          "SliderCrank": (ROOT / "models" / "slider_crank.py", None, 4.0, 0.05,
                          {"torque": 0.5}),
          "Andrews": (ROOT / "models" / "benchmarks" / "andrews.py", None, 0.03, 1e-3, {}),
          # (its derivation takes half a minute of CPU: measured here, not in the tests)
          "Bicycle": (ROOT / "models" / "benchmarks" / "bicycle.py", None, 1.0, 0.01, {})}


def build(model, rename, fmi, dest, platforms="linux64"):
    subprocess.run([sys.executable, "-m", "cvfmu.cli", "build", "--native", str(model), "--fmi",
                    str(fmi), "--platforms", platforms, "--dest", str(dest)]
                   + (["--name", rename] if rename else []), check=True, capture_output=True)
    (fmu,) = dest.glob("*.fmu")
    return fmu


def relative(a, b, names):
    return {n: float(np.max(np.abs(a[n] - b[n])) / max(np.max(np.abs(b[n])), 1e-300))
            for n in names}


def outputs(fmu):
    return [v.name for v in read_model_description(str(fmu)).modelVariables
            if v.causality == "output" and not v.dimensions and v.type in ("Real", "Float64")]


def main():
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.environ["CVFMU_CACHE"] = str(tmp / "cache")
        built = {}
        for name, (model, rename, stop, step, start) in MODELS.items():
            windows = "linux64,win64" if name == "FourBar" and shutil.which(
                "x86_64-w64-mingw32-gcc") else "linux64"
            two = build(model, rename, 2, tmp / f"{name}2", windows)
            three = build(model, rename, 3, tmp / f"{name}3")
            built[name] = two, three
            names = outputs(two)
            for integrator in ("kutta_merson", "DOP853"):
                s = {**start, "integrator": integrator}
                a = simulate_fmu(str(two), stop_time=stop, output_interval=step,
                                 start_values=s, output=names + ["n_steps"])
                b = simulate_fmu(str(three), stop_time=stop, output_interval=step,
                                 start_values=s, output=names + ["n_steps"])
                worst = max(relative(a, b, names).items(), key=lambda kv: kv[1])
                print(f"FMI 3.0 vs FMI 2.0, {name} {stop:g} s {integrator}: steps equal "
                      f"{bool(np.array_equal(a['n_steps'], b['n_steps']))} "
                      f"({int(b['n_steps'][-1])}), largest relative difference "
                      f"{worst[1]:.2g} ({worst[0]})")
        plain_compile(built["FourBar"][1], tmp)
        windows_under_wine(built["FourBar"][0], tmp)
        hosts(*built["FourBar"], tmp)


def plain_compile(fmu, tmp):
    folder = tmp / "plain"
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    shutil.rmtree(folder / "binaries")
    (folder / "binaries" / "x86_64-linux").mkdir(parents=True)
    subprocess.run("cc -shared sources/*.c -lm -o binaries/x86_64-linux/FourBar.so",
                   shell=True, cwd=folder, check=True)
    shutil.make_archive(str(tmp / "plain_fmu"), "zip", folder)
    names = ["q1", "q2", "q3", "u1", "KE"]
    a = simulate_fmu(str(tmp / "plain_fmu.zip"), stop_time=100.0, output=names)
    b = simulate_fmu(str(fmu), stop_time=100.0, output=names)
    worst = max(relative(a, b, names).items(), key=lambda kv: kv[1])
    print(f"cc -shared sources/*.c -lm vs the shipped FMI 3.0 binary, FourBar 100 s: largest "
          f"relative difference {worst[1]:.2g} ({worst[0]})")


def windows_under_wine(fmu, tmp):
    wine = shutil.which("wine64") or ("/usr/lib/wine/wine64"
                                      if os.access("/usr/lib/wine/wine64", os.X_OK) else None)
    if not (wine and shutil.which("x86_64-w64-mingw32-gcc")):
        print("win64 under Wine: not measured (MinGW-w64 or Wine missing)")
        return
    import fmpy

    headers = Path(fmpy.__file__).parent / "c-code"
    source = ROOT / "tests" / "c_host" / "fmi2_host.c"
    subprocess.run(["cc", "-O1", f"-I{headers}", "-o", str(tmp / "host"), str(source), "-ldl"],
                   check=True)
    subprocess.run(["x86_64-w64-mingw32-gcc", "-O1", "-D__USE_MINGW_ANSI_STDIO=1",
                    f"-I{headers}", "-o", str(tmp / "host.exe"), str(source)], check=True)
    folder = tmp / "windows"
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = ["q1", "q2", "q3", "u1", "KE"]
    env = {**os.environ, "WINEDEBUG": "-all", "WINEPREFIX": str(tmp / "wineprefix")}
    for integrator in ("kutta_merson", "DOP853"):
        arguments = ["FourBar", md.guid, "0.1", "1000", f"text:{vr['integrator']}={integrator}",
                     *[f"get:{vr[n]}" for n in names]]
        a = np.loadtxt(subprocess.run([str(tmp / "host"), str(folder), *arguments],
                                      capture_output=True, text=True, check=True
                                      ).stdout.splitlines(), delimiter=",")
        b = np.loadtxt(subprocess.run([wine, str(tmp / "host.exe"), f"Z:{folder}", *arguments],
                                      env=env, capture_output=True, text=True, check=True
                                      ).stdout.splitlines(), delimiter=",")
        gaps = {n: float(np.max(np.abs(a[:, k] - b[:, k])) / np.max(np.abs(a[:, k])))
                for k, n in enumerate(names, start=1)}
        worst = max(gaps.items(), key=lambda kv: kv[1])
        print(f"win64 DLL under Wine vs linux64, FourBar 100 s {integrator}: largest relative "
              f"difference {worst[1]:.2g} ({worst[0]}); bit-equal "
              f"{bool(np.array_equal(a, b))}")
    server = Path(wine).with_name("wineserver")
    if server.exists():
        subprocess.run([str(server), "-k"], env=env, capture_output=True)


def hosts(two, three, tmp):
    """The four-bar PI chain (scenarios/chains/fourbar_pi) in ecos with the FMI 3.0 FourBar and
    as fmucontainer's container in fmpy, against the FMI 2.0 chain in cvfmu's fmpy master (as
    tests/native/test_hosts.py builds them; the ecos chains without the q, u start bindings, which
    FMI 3.0's arrays q_0, u_0 cannot take)."""
    import dataclasses
    import re

    from cvfmu.chains import engines, ssp as chains
    from cvfmu.fmi.build import BUILT_IN, build_unit

    kind, target, experiment = BUILT_IN["SpeedController"]
    controller = build_unit("SpeedController", kind, target, experiment, tmp / "controller")
    source = tmp / "chain"
    source.mkdir()
    ssd = (ROOT / "scenarios/chains/fourbar_pi/SystemStructure.ssd").read_text()
    (source / "SystemStructure.ssd").write_text(
        re.sub(r'\s*<ssv:Parameter name="[qu]\d_0">.*?</ssv:Parameter>', "", ssd))

    def packed(chain_source, fourbar, name):
        folder = tmp / name
        folder.mkdir()
        shutil.copyfile(fourbar, folder / "FourBar.fmu")
        shutil.copyfile(controller, folder / "SpeedController.fmu")
        return chains.pack(chain_source, folder, folder / "fourbar_pi.ssp")

    chain = chains.load(packed(source, two, "ecos2"))
    reference = engines.run(chain, "fmpy")
    for label, path in (("FMI 3.0", packed(source, three, "ecos3")), ("FMI 2.0", chain.path)):
        mine = engines.run(dataclasses.replace(chain, path=path), "ecos")
        gap = max((float(np.max(np.abs(mine[k] - reference[k]))), k) for k in reference.values)
        print(f"ecos with the {label} FourBar vs the FMI 2.0 chain in fmpy: largest difference "
              f"{gap[0]:.2g} ({gap[1]})")
    from fmu_manipulation_toolbox.assembly import AssemblyNode

    chain = chains.load(packed(ROOT / "scenarios/chains/fourbar_pi", two, "container"))
    reference = engines.run(chain, "fmpy")
    work = tmp / "assembly"
    work.mkdir()
    node = AssemblyNode("fourbar_pi.fmu", step_size=chain.step, auto_link=False,
                        auto_input=False, auto_output=False)
    files = {}
    for c in chain.components.values():
        files[c.name] = Path(c.source).name
        shutil.copyfile(c.fmu, work / files[c.name])
        node.add_fmu(files[c.name])
        for name, value in c.bindings.items():
            node.add_start_value(files[c.name], name,
                                 str(int(value)) if isinstance(value, bool) else repr(value))
    for link in chain.connections:
        node.add_link(files[link.start[0]], link.start[1], files[link.end[0]], link.end[1])
    for element, variable in chain.recorded():
        node.add_output(files[element], variable, f"{element}_{variable}")
    node.make_fmu(work)
    result = simulate_fmu(str(work / "fourbar_pi.fmu"), stop_time=chain.stop_time,
                          output_interval=chain.step)
    gap = max((float(np.max(np.abs(result[k.replace(".", "_")][1:] - reference[k]))), k)
              for k in reference.values)
    print(f"fmucontainer's container of the FMI 2.0 chain in fmpy vs the chain in fmpy: "
          f"largest difference {gap[0]:.2g} ({gap[1]})")


if __name__ == "__main__":
    main()
