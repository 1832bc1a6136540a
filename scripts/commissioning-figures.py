#!/usr/bin/env python3
"""The figures of issue 12 ("commissioning a real stage"), measured on the real binaries.

For each of the mock's profiles (m663, milder, stronger, heavy-tool, incline), in lockstep
(`pum-mock --apply-delay 1`, the bridge in free pace) and in realtime (`pum-mock --mode
realtime`, USB):

1. `pum-bridge identify`: b/m and T/m against the profile's true linear part (nominal x
   mismatch, per true mass), the breakaway levels, the fit on the validation segment;
2. `track` ITSMAIBC, sine 1/5/10 Hz 2 mm, with `--plant <identified> --gains auto` and with
   the laws on (47) (`--gains stable`, the default, and `--gains auto`): e_rms, saturation, mean
   |du|, and the pre-flight's predicted e_rms beside the measured one.

Then the 800 Hz case: lockstep (`pum-mock --rate 800 --apply-delay 1`, `track --rate 800
--compensate 1 --pace free`) and realtime (`pum-mock --mode realtime --link rs232:115200`,
`track --link rs232:115200 --rate 800`), sine 1 Hz 2 mm, gains auto / stable / paper, and with
a plant file identified at 800 Hz on the same link.

Every run on a fresh mock. Needs the binaries built (`cargo build --workspace --bins`, or
`--release` and `--target-dir`); not part of CI (several minutes, wall-clock runs).

    scripts/commissioning-figures.py [--bin target/debug] [--out DIR] [--quick]
        [--profiles m663,...] [--modes lockstep,realtime] [--skip-800 | --only-800] [--repeat N] [--usb-frame]

`--repeat N` runs every realtime track N times on fresh mocks and reports the medians (with
each run's e_rms beside them): one realtime run says as much about the host as about the loop.

Writes DIR/figures.json and prints the tables (markdown).
"""

import argparse
import json
import pathlib
import signal
import subprocess
import sys
import tempfile
import tomllib

PROFILES = {
    "m663": "m663.toml",
    "milder": "m663-milder.toml",
    "stronger": "m663-stronger.toml",
    "heavy-tool": "m663-heavy-tool.toml",
    "incline": "m663-incline.toml",
}
ROOT = pathlib.Path(__file__).resolve().parent.parent


class Mock:
    def __init__(self, exe, args, workdir):
        self.dir = pathlib.Path(tempfile.mkdtemp(dir=workdir))
        self.serial = self.dir / "gcs"
        self.can = self.dir / "can"
        self.proc = subprocess.Popen(
            [str(exe), "--serial-link", str(self.serial), "--can", f"slcan:{self.can}", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        line = self.proc.stdout.readline()
        if not line.startswith("pum-mock: serial"):
            raise RuntimeError(f"pum-mock did not start: {line!r}")

    def close(self):
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def bridge(exe, args):
    p = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=600)
    return p.returncode, p.stdout + p.stderr


def truth(profile):
    p = tomllib.loads((ROOT / "device-mock/profiles" / PROFILES[profile]).read_text())
    n, m, f = p["nominal"], p["mismatch"], p["friction"]
    mass = m["mass_ratio"]
    return {
        "b": m["damping_ratio"] * n["damping_per_s"] / mass,
        "b_with_viscous": (m["damping_ratio"] + f["viscous_ratio"]) * n["damping_per_s"] / mass,
        "T": n["force_constant_mm_s2_per_v"] / mass,
        "breakaway_pos_v": f["breakaway_pos_v"],
        "breakaway_neg_v": f["breakaway_neg_v"],
    }


def rel(a, b):
    return abs(a - b) / abs(b)


def run_identify(a, mock_args, link_args, out):
    mock = Mock(a.mock_exe, mock_args, a.work)
    try:
        code, text = bridge(
            a.bridge_exe,
            ["identify", "--port", str(mock.serial), "--can", f"slcan:{mock.can}",
             "--out", str(out), *link_args],
        )
    finally:
        mock.close()
    if code != 0:
        return {"exit": code, "text": text[-2000:]}
    j = json.loads((out / "identify.json").read_text())
    j["exit"] = code
    return j


def run_track(a, mock_args, link_args, out, extra):
    mock = Mock(a.mock_exe, mock_args, a.work)
    try:
        code, text = bridge(
            a.bridge_exe,
            ["track", "--port", str(mock.serial), "--can", f"slcan:{mock.can}",
             "--out", str(out), "--controller", "itsmaibc", "--wave", "sine", "--amp", "2",
             *link_args, *extra],
        )
    finally:
        mock.close()
    report = out / "report.json"
    if not report.exists():
        return {"exit": code, "text": text[-2000:]}
    r = json.loads(report.read_text())["runs"][0]
    p = r.get("preflight") or {}
    return {
        "exit": code,
        "e_rms_um": None if r.get("e_rms_mm") is None else r["e_rms_mm"] * 1e3,
        "saturated_percent": None if r.get("saturated_fraction") is None else 100 * r["saturated_fraction"],
        "mean_abs_du_v": r.get("chatter_v_per_sample"),
        "preflight_verdict": p.get("verdict"),
        "preflight_e_rms_um": None if p.get("e_rms_mm") is None else p["e_rms_mm"] * 1e3,
        "preflight_saturated_percent": None if p.get("saturated_fraction") is None else 100 * p["saturated_fraction"],
        "preflight_mean_abs_du_v": p.get("mean_abs_du_v"),
        "compensation": (r.get("compensation") or {}).get("applied_samples"),
        "effective_delay_samples": (r.get("timing") or {}).get("effective_delay_samples"),
    }


def median(xs):
    xs = sorted(x for x in xs if x is not None)
    if not xs:
        return None
    n = len(xs)
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


def run_track_repeated(a, mock_args, link_args, out, extra, times):
    """`times` runs on fresh mocks; the medians of the figures, every run kept under "runs"."""
    if times > 1:
        out.mkdir(parents=True, exist_ok=True)
    runs = [run_track(a, mock_args, link_args, out / f"try{i}" if times > 1 else out, extra) for i in range(times)]
    if times == 1:
        return runs[0]
    keys = ["e_rms_um", "saturated_percent", "mean_abs_du_v", "preflight_e_rms_um",
            "preflight_saturated_percent", "preflight_mean_abs_du_v", "compensation", "effective_delay_samples"]
    r = {k: median([x.get(k) for x in runs]) for k in keys}
    r["exit"] = max(x["exit"] for x in runs)
    r["exits"] = [x["exit"] for x in runs]
    r["preflight_verdict"] = runs[0].get("preflight_verdict")
    r["e_rms_um_runs"] = [x.get("e_rms_um") for x in runs]
    r["runs"] = runs
    return r


def fmt(x, spec=".2f"):
    return "-" if x is None else format(x, spec)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(ROOT / "target/debug"))
    ap.add_argument("--out", default=None)
    ap.add_argument("--quick", action="store_true", help="m663 only, lockstep only")
    ap.add_argument("--profiles", default=",".join(PROFILES))
    ap.add_argument("--modes", default="lockstep,realtime")
    ap.add_argument("--skip-800", action="store_true", help="leave out the 800 Hz case")
    ap.add_argument("--only-800", action="store_true", help="the 800 Hz case alone")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run each realtime track N times and report the median (lockstep is deterministic: once)")
    ap.add_argument("--usb-frame", action="store_true",
                    help="realtime mock with --link usb:frame (the 1 ms USB frame) instead of the bare pty")
    a = ap.parse_args()
    a.bridge_exe = pathlib.Path(a.bin) / "pum-bridge"
    a.mock_exe = pathlib.Path(a.bin) / "pum-mock"
    out = pathlib.Path(a.out or tempfile.mkdtemp(prefix="commissioning-"))
    out.mkdir(parents=True, exist_ok=True)
    a.work = out
    profiles = [] if a.only_800 else ["m663"] if a.quick else a.profiles.split(",")
    modes = ["lockstep"] if a.quick else a.modes.split(",")
    figures = {"profiles": [], "rs232_800hz": []}

    print("## identify, then track with the identified plant\n")
    print("| profile | mode | b/m (true) | err % | T/m (true) | err % | Fs+ (true) | err % | Fs- (true) | err % | delay | fit % | val % |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    tracks = []
    for profile in profiles:
        t = truth(profile)
        for mode in modes:
            mock_args = ["--profile", profile] + (["--apply-delay", "1"] if mode == "lockstep" else ["--mode", "realtime"] + (["--link", "usb:frame"] if a.usb_frame else []))
            times = a.repeat if mode == "realtime" else 1
            link_args = ["--link", "usb"] + (["--max-consecutive-misses", "5"] if mode == "realtime" else [])
            base = out / f"{profile}-{mode}"
            base.mkdir(exist_ok=True)
            idj = run_identify(a, mock_args, link_args, base / "identify")
            entry = {"profile": profile, "mode": mode, "truth": t, "identify": idj, "tracks": []}
            if idj.get("exit") == 0:
                m, f = idj["model"], idj["friction"]
                print(
                    f"| {profile} | {mode} | {m['damping_per_s']:.1f} ({t['b']:.1f}) | {100 * rel(m['damping_per_s'], t['b']):.1f} "
                    f"| {m['force_constant_mm_s2_per_v']:.0f} ({t['T']:.0f}) | {100 * rel(m['force_constant_mm_s2_per_v'], t['T']):.1f} "
                    f"| {f['breakaway_pos_v']:.3f} ({t['breakaway_pos_v']}) | {100 * rel(f['breakaway_pos_v'], t['breakaway_pos_v']):.1f} "
                    f"| {f['breakaway_neg_v']:.3f} ({t['breakaway_neg_v']}) | {100 * rel(f['breakaway_neg_v'], t['breakaway_neg_v']):.1f} "
                    f"| {m['delay_samples']:.3f} | {idj['fit_percent']:.1f} | {idj['validation_fit_percent']:.1f} |",
                    flush=True,
                )
                plant = base / "identify" / "plant.toml"
                for freq in ["1", "5", "10"]:
                    for label, extra in [
                        ("plant+auto", ["--plant", str(plant), "--gains", "auto"]),
                        ("(47) stable", ["--gains", "stable"]),
                        ("(47) auto", ["--gains", "auto"]),
                    ]:
                        name = f"track-{freq}hz-{label.replace(' ', '-').replace('(', '').replace(')', '').replace('+', '-')}"
                        r = run_track_repeated(a, mock_args, link_args + ["--freq", freq, "--duration", "5"], base / name, extra, times)
                        r.update({"freq": freq, "laws": label})
                        entry["tracks"].append(r)
                        tracks.append((profile, mode, r))
            else:
                print(f"| {profile} | {mode} | identify failed (exit {idj.get('exit')}) |", flush=True)
            figures["profiles"].append(entry)

    print("\n## track ITSMAIBC, sine 2 mm: e_rms µm / saturated % / mean |du| V; pre-flight e_rms µm (verdict)\n")
    print("| profile | mode | Hz | laws | exit | e_rms | sat % | du V | pre-flight e_rms | pred/meas | e_rms of each run |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for profile, mode, r in tracks:
        ratio = None
        if r.get("e_rms_um") and r.get("preflight_e_rms_um"):
            ratio = r["preflight_e_rms_um"] / r["e_rms_um"]
        print(
            f"| {profile} | {mode} | {r['freq']} | {r['laws']} | {r['exit']} | {fmt(r.get('e_rms_um'))} | {fmt(r.get('saturated_percent'), '.1f')} "
            f"| {fmt(r.get('mean_abs_du_v'), '.3f')} | {fmt(r.get('preflight_e_rms_um'))} ({r.get('preflight_verdict')}) | {fmt(ratio)} "
            f"| {' '.join(fmt(x) for x in r.get('e_rms_um_runs', [])) or '-'} |"
        )

    if not (a.quick or a.skip_800):
        print("\n## 800 Hz, one sample of delay: ITSMAIBC, sine 1 Hz 2 mm\n")
        print("| setup | gains | exit | e_rms µm | sat % | du V | pre-flight (e_rms, sat %, du) | verdict | e_rms of each run |")
        print("|---|---|---|---|---|---|---|---|---|")
        cases = [
            ("lockstep", ["--rate", "800", "--apply-delay", "1"], ["--link", "usb", "--rate", "800", "--compensate", "1", "--pace", "free"]),
            ("realtime rs232:115200", ["--mode", "realtime", "--link", "rs232:115200"], ["--link", "rs232:115200", "--rate", "800", "--max-consecutive-misses", "5"]),
        ]
        for setup, mock_args, link_args in cases:
            base = out / f"800hz-{setup.split()[0]}"
            base.mkdir(exist_ok=True)
            idj = run_identify(a, mock_args, [x for x in link_args if x not in ("--compensate", "1")], base / "identify")
            plant = base / "identify" / "plant.toml"
            runs = [("auto", ["--gains", "auto"]), ("stable", ["--gains", "stable"]), ("paper", ["--gains", "paper"])]
            if idj.get("exit") == 0:
                runs.append(("plant+auto", ["--plant", str(plant), "--gains", "auto"]))
            for label, extra in runs:
                largs = list(link_args)
                if label == "plant+auto" and "--compensate" in largs:
                    i = largs.index("--compensate")
                    del largs[i:i + 2]
                times = a.repeat if setup.startswith("realtime") else 1
                r = run_track_repeated(a, mock_args, largs + ["--freq", "1", "--duration", "5"], base / f"track-{label.replace('+', '-')}", extra, times)
                r.update({"setup": setup, "gains": label, "identify": {k: idj.get(k) for k in ("model", "fit_percent", "validation_fit_percent", "friction")}})
                figures["rs232_800hz"].append(r)
                print(
                    f"| {setup} | {label} | {r['exit']} | {fmt(r.get('e_rms_um'))} | {fmt(r.get('saturated_percent'), '.1f')} | {fmt(r.get('mean_abs_du_v'), '.3f')} "
                    f"| {fmt(r.get('preflight_e_rms_um'))}, {fmt(r.get('preflight_saturated_percent'), '.1f')}, {fmt(r.get('preflight_mean_abs_du_v'), '.3f')} | {r.get('preflight_verdict')} "
                    f"| {' '.join(fmt(x) for x in r.get('e_rms_um_runs', [])) or '-'} |",
                    flush=True,
                )
            if idj.get("exit") == 0:
                m = idj["model"]
                print(f"\n{setup}, identified at 800 Hz: b {m['damping_per_s']:.1f}, T {m['force_constant_mm_s2_per_v']:.0f}, delay {m['delay_samples']:.3f} samples, validation fit {idj['validation_fit_percent']:.1f} %\n")

    (out / "figures.json").write_text(json.dumps(figures, indent=1))
    print(f"\nfigures: {out / 'figures.json'}", file=sys.stderr)


if __name__ == "__main__":
    main()
