#!/usr/bin/env python3
"""The VM suite's harness: boots a QEMU guest whose init is follower-vm-init and reads the
verdict from its serial console. See docs/testing-vm.md.

    python3 tests/vm/vm.py            # from anywhere; exit 0 = every scenario passed

Steps (each cached under $FOLLOWER_VM_CACHE, default ${XDG_CACHE_HOME:-~/.cache}/follower-vm):
1. a private apt configuration (its own lists and archives; the machine's apt is untouched)
   whose mirror is the one of this machine's own apt sources, with two suites: the machine's
   release (QEMU, kmod) and the kernel's suite ($FOLLOWER_VM_KERNEL_SUITE, default
   trixie-backports: its kernels have vivid and gpio-sim);
2. the kernel version looked up from that suite's linux-image-amd64, never pinned;
3. `apt-get download` of the kernel, its modules, qemu-system-x86 and the libraries it needs
   that the machine lacks (never `apt-get install`: qemu-system-x86 conflicts with the
   installed qemu-utils), extracted with `dpkg -x`;
4. the modules vivid and gpio-sim need (`modprobe --show-depends`, decompressed);
5. `cargo build --release -p follower -p follower-vm`, and an initramfs (newc, written
   here) with the two binaries, the libraries they link and the modules;
6. qemu-system-x86_64 under TCG (KVM here is a paravirtual variant that fails with an
   internal error and then hangs QEMU), inside `timeout`; the console's VM-RESULT lines are
   printed and the VM-VERDICT line decides the exit status.
"""

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
CACHE = Path(
    os.environ.get("FOLLOWER_VM_CACHE")
    or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "follower-vm"
)
KERNEL_SUITE = os.environ.get("FOLLOWER_VM_KERNEL_SUITE", "trixie-backports")
BOOT_TIMEOUT_S = int(os.environ.get("FOLLOWER_VM_TIMEOUT_S", "150"))
LIST_MAX_AGE_S = 24 * 3600
# The modules the guest needs (their dependencies are looked up).
MODULES = ["vivid", "gpio-sim"]
MODULE_PARAMS = {"vivid": "n_devs=1 node_types=0x1"}
# The scenarios tests/vm/src/main.rs reports, in its order (and "boot", from its start).
EXPECTED_SCENARIOS = ("boot", "cameras", "record", "formats", "error-injection", "run",
                      "camera-loss", "sigterm")


def log(msg):
    print(f"vm: {msg}", flush=True)


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, **kw)


def host_release():
    for line in Path("/etc/os-release").read_text().splitlines():
        if line.startswith("VERSION_CODENAME="):
            return line.split("=", 1)[1].strip().strip('"')
    sys.exit("vm: /etc/os-release has no VERSION_CODENAME")


def apt_sources():
    """(uri, suites, signed_by) of every enabled deb source of this machine."""
    entries = []
    d = Path("/etc/apt/sources.list.d")
    files = sorted(d.glob("*.sources")) if d.is_dir() else []
    for f in files:
        for block in re.split(r"\n\s*\n", f.read_text()):
            fields = {}
            for line in block.splitlines():
                if line.startswith("#") or ":" not in line or line[0].isspace():
                    continue
                k, v = line.split(":", 1)
                fields[k.strip().lower()] = v.strip()
            if "deb" not in fields.get("types", "").split():
                continue
            if fields.get("enabled", "yes").lower() == "no":
                continue
            for uri in fields.get("uris", "").split():
                entries.append((uri, fields.get("suites", "").split(), fields.get("signed-by")))
    lists = [Path("/etc/apt/sources.list")] + (sorted(d.glob("*.list")) if d.is_dir() else [])
    for f in lists:
        if not f.is_file():
            continue
        for line in f.read_text().splitlines():
            m = re.match(r"\s*deb\s+(\[[^\]]*\]\s+)?(\S+)\s+(\S+)", line)
            if m:
                opts = m.group(1) or ""
                sb = re.search(r"signed-by=(\S+?)[\s\]]", opts)
                entries.append((m.group(2), [m.group(3)], sb.group(1) if sb else None))
    return entries


def mirror_for(release):
    """The Debian mirror this machine uses for its own release."""
    for uri, suites, signed_by in apt_sources():
        if release in suites:
            return uri.rstrip("/"), signed_by
    sys.exit(f"vm: no apt source of this machine serves {release!r}")


class Apt:
    """apt-get/apt-cache with a private configuration under CACHE/apt."""

    def __init__(self, release):
        self.dir = CACHE / "apt"
        mirror, signed_by = mirror_for(release)
        keyring = signed_by or "/usr/share/keyrings/debian-archive-keyring.gpg"
        for sub in ["etc/sources.list.d", "etc/preferences.d", "etc/apt.conf.d",
                    "state/lists/partial", "cache/archives/partial"]:
            (self.dir / sub).mkdir(parents=True, exist_ok=True)
        sources = (
            f"Types: deb\nURIs: {mirror}\nSuites: {release} {KERNEL_SUITE}\n"
            f"Components: main\nSigned-By: {keyring}\n"
        )
        src = self.dir / "etc/sources.list.d/follower-vm.sources"
        changed = not src.is_file() or src.read_text() != sources
        src.write_text(sources)
        conf = self.dir / "apt.conf"
        conf.write_text(
            f'Dir::Etc "{self.dir}/etc";\n'
            'Dir::Etc::SourceList "/dev/null";\n'
            f'Dir::Etc::SourceParts "{self.dir}/etc/sources.list.d";\n'
            f'Dir::Etc::Parts "{self.dir}/etc/apt.conf.d";\n'
            f'Dir::Etc::PreferencesParts "{self.dir}/etc/preferences.d";\n'
            f'Dir::State "{self.dir}/state";\n'
            'Dir::State::status "/var/lib/dpkg/status";\n'
            f'Dir::Cache "{self.dir}/cache";\n'
            'APT::Architecture "amd64";\n'
            'APT::Sandbox::User "root";\n'
        )
        self.env = dict(os.environ, APT_CONFIG=str(conf), LC_ALL="C")
        stamp = self.dir / "updated"
        if changed or not stamp.is_file() or time.time() - stamp.stat().st_mtime > LIST_MAX_AGE_S:
            log(f"apt-get update ({mirror}: {release} {KERNEL_SUITE})")
            run(["apt-get", "-q", "update"], env=self.env, stdout=subprocess.DEVNULL)
            stamp.touch()

    def show(self, spec):
        r = subprocess.run(["apt-cache", "show", "--no-all-versions", spec], env=self.env,
                           capture_output=True, text=True)
        return r.stdout if r.returncode == 0 else None

    def download(self, specs, dest):
        """Downloads the .deb of each spec into dest (skipped when already there)."""
        dest.mkdir(parents=True, exist_ok=True)
        files = []
        missing = []
        for spec in specs:
            info = self.show(spec)
            if info is None:
                sys.exit(f"vm: no package {spec} in the private apt lists")
            # apt-get download's file name: the version's epoch colon is escaped.
            fname = "{}_{}_{}.deb".format(field(info, "Package"),
                                          field(info, "Version").replace(":", "%3a"),
                                          field(info, "Architecture"))
            files.append(dest / fname)
            if not (dest / fname).is_file():
                missing.append(spec)
        if missing:
            log(f"apt-get download {' '.join(missing)}")
            run(["apt-get", "-q", "download", *missing], env=self.env, cwd=dest,
                stdout=subprocess.DEVNULL)
        return files


def field(info, name):
    m = re.search(rf"^{name}: (.*)$", info, re.M)
    return m.group(1).strip() if m else ""


def installed(pkg):
    r = subprocess.run(["dpkg-query", "-W", "-f=${db:Status-Status}", pkg],
                       capture_output=True, text=True)
    return r.returncode == 0 and r.stdout.strip() == "installed"


# Depends of qemu-system-x86 that a headless, network-less -kernel boot does not use (network
# boot ROMs), and packages whose own Depends are only for modules not loaded here
# (qemu-system-common brings the TCG accelerator module, and GUI/audio modules with their
# libraries). The ldd check after extraction proves the emulator itself lacks nothing.
QEMU_UNNEEDED = {"ipxe-qemu"}
QEMU_NO_RECURSE = {"qemu-system-common"}


def qemu_packages(apt, release):
    """qemu-system-x86 and every Depends (recursively) that this machine does not have."""
    want, queue = [], ["qemu-system-x86"]
    while queue:
        pkg = queue.pop(0)
        if pkg in want:
            continue
        info = apt.show(f"{pkg}/{release}")
        if info is None:
            sys.exit(f"vm: {pkg} not found in {release}")
        want.append(pkg)
        if pkg in QEMU_NO_RECURSE:
            continue
        for dep in field(info, "Depends").split(","):
            name = dep.split("|")[0].split("(")[0].split(":")[0].strip()
            if name and name not in want and name not in QEMU_UNNEEDED and not installed(name):
                queue.append(name)
    return [f"{p}/{release}" for p in want]


def extract(debs, root):
    stamp = root / ".extracted"
    names = "\n".join(sorted(d.name for d in debs))
    if stamp.is_file() and stamp.read_text() == names:
        return
    shutil.rmtree(root, ignore_errors=True)
    root.mkdir(parents=True)
    for d in debs:
        run(["dpkg", "-x", str(d), str(root)])
    stamp.write_text(names)


def kernel_version(apt):
    info = apt.show(f"linux-image-amd64/{KERNEL_SUITE}")
    if info is None:
        sys.exit(f"vm: no linux-image-amd64 in {KERNEL_SUITE}")
    m = re.search(r"linux-image-(\S+?-amd64)\b", field(info, "Depends"))
    if not m:
        sys.exit(f"vm: cannot read the kernel version from: {field(info, 'Depends')}")
    return m.group(1)


def modules(apt, release, kver):
    """CACHE/modules-KVER: the decompressed .ko files and their load order."""
    out = CACHE / f"modules-{kver}"
    if (out / "order").is_file():
        return out
    debs = apt.download([f"linux-modules-{kver}/{KERNEL_SUITE}"], CACHE / "debs")
    tools = CACHE / "kmod"
    extract(apt.download([f"kmod/{release}"], CACHE / "debs"), tools)
    for name in ["depmod", "modprobe"]:
        link = tools / "bin" / name
        if not link.exists():
            link.symlink_to("kmod")
    tree = CACHE / "modtree"
    shutil.rmtree(tree, ignore_errors=True)
    extract(debs, tree)
    (tree / "lib").symlink_to("usr/lib")
    log(f"depmod {kver}")
    run([str(tools / "bin/depmod"), "-b", str(tree), kver], stderr=subprocess.DEVNULL)
    tmp = CACHE / f"modules-{kver}.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    order = []
    for mod in MODULES:
        r = run([str(tools / "bin/modprobe"), "-d", str(tree), "-S", kver, "--show-depends", mod],
                capture_output=True, text=True)
        for line in r.stdout.splitlines():
            parts = line.split()
            if len(parts) < 2 or parts[0] != "insmod":
                continue
            src = Path(parts[1])
            name = re.sub(r"\.(xz|zst|gz)$", "", src.name)
            if name in order:
                continue
            data = decompress(src)
            (tmp / name).write_bytes(data)
            order.append(name)
    for mod, params in MODULE_PARAMS.items():
        (tmp / f"{mod}.ko.params").write_text(params)
    (tmp / "order").write_text("\n".join(order) + "\n")
    shutil.rmtree(out, ignore_errors=True)
    tmp.rename(out)
    shutil.rmtree(tree, ignore_errors=True)
    return out


def decompress(path):
    if path.suffix == ".xz":
        return run(["xz", "-dc", str(path)], capture_output=True).stdout
    if path.suffix == ".zst":
        return run(["zstd", "-dc", str(path)], capture_output=True).stdout
    if path.suffix == ".gz":
        return run(["gzip", "-dc", str(path)], capture_output=True).stdout
    return path.read_bytes()


def linked_libraries(binary):
    r = run(["ldd", str(binary)], capture_output=True, text=True)
    libs = []
    for line in r.stdout.splitlines():
        if "not found" in line:
            sys.exit(f"vm: {binary}: {line.strip()}")
        m = re.search(r"(/\S+)", line.split("=>")[-1])
        if m:
            libs.append(Path(m.group(1)))
    return libs


class Newc:
    """A cpio newc archive, the initramfs format the kernel unpacks."""

    def __init__(self):
        self.data = bytearray()
        self.ino = 1

    def _entry(self, name, mode, body=b""):
        name_b = name.encode() + b"\0"
        hdr = "070701" + "".join(f"{v:08x}" for v in [
            self.ino, mode, 0, 0, 1, 0, len(body), 0, 0, 0, 0, len(name_b), 0])
        self.ino += 1
        self.data += hdr.encode() + name_b
        self.data += b"\0" * (-len(self.data) % 4)
        self.data += body
        self.data += b"\0" * (-len(self.data) % 4)

    def dir(self, name):
        self._entry(name, 0o040755)

    def file(self, name, body, mode=0o100644):
        self._entry(name, mode, body)

    def symlink(self, name, target):
        self._entry(name, 0o120777, target.encode())

    def finish(self):
        self._entry("TRAILER!!!", 0)
        return bytes(self.data)


def build_binaries():
    log("cargo build --release -p follower -p follower-vm")
    run(["cargo", "build", "--release", "--quiet", "-p", "follower", "-p", "follower-vm"],
        cwd=REPO)
    target = Path(os.environ.get("CARGO_TARGET_DIR") or REPO / "target")
    if not target.is_absolute():
        target = REPO / target
    return target / "release/follower", target / "release/follower-vm-init", target


def initramfs(follower, init, mods, work):
    arc = Newc()
    made = set()

    def parents(path):
        parts = Path(path).parts[:-1]
        for i in range(1, len(parts) + 1):
            d = "/".join(parts[:i])
            if d not in made:
                made.add(d)
                arc.dir(d)

    for d in ["dev", "proc", "sys", "tmp", "bin", "modules"]:
        made.add(d)
        arc.dir(d)
    for name, src in [("init", init), ("bin/follower", follower)]:
        out = work / Path(name).name
        run(["strip", "-o", str(out), str(src)])
        arc.file(name, out.read_bytes(), 0o100755)
    libs = set()
    for src in [init, follower]:
        libs.update(linked_libraries(src))
    for lib in sorted(libs):
        rel = str(lib).lstrip("/")
        parents(rel)
        arc.file(rel, lib.resolve().read_bytes(), 0o100755)
    for f in sorted(mods.iterdir()):
        arc.file(f"modules/{f.name}", f.read_bytes())
    image = work / "initramfs.cpio"
    image.write_bytes(arc.finish())
    return image


ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\x1b[()][A-Z0-9]|\x1bc")


def qemu_env(qemu_root):
    """The environment that runs the extracted QEMU with its extracted libraries."""
    dirs = [qemu_root / d / "x86_64-linux-gnu" for d in ["usr/lib", "lib"]]
    return dict(os.environ, LD_LIBRARY_PATH=":".join(str(d) for d in dirs),
                QEMU_MODULE_DIR=str(dirs[0] / "qemu"))


def boot(qemu_root, kernel, image, work):
    qemu = qemu_root / "usr/bin/qemu-system-x86_64"
    env = qemu_env(qemu_root)
    cmd = [
        "timeout", "--kill-after=5", str(BOOT_TIMEOUT_S), str(qemu),
        "-L", str(qemu_root / "usr/share/seabios"), "-L", str(qemu_root / "usr/share/qemu"),
        "-accel", "tcg", "-smp", "2", "-m", "512", "-nographic", "-monitor", "none",
        "-no-reboot", "-nic", "none",
        "-kernel", str(kernel), "-initrd", str(image),
        "-append", "console=ttyS0 panic=-1 quiet loglevel=3 rdinit=/init",
    ]
    log(f"booting {kernel.parent.name} under TCG (timeout {BOOT_TIMEOUT_S} s)")
    t0 = time.monotonic()
    console = work / "console.log"
    with open(console, "wb") as out:
        r = subprocess.run(cmd, env=env, stdin=subprocess.DEVNULL, stdout=out,
                           stderr=subprocess.STDOUT)
    wall = time.monotonic() - t0
    text = ANSI.sub("", console.read_bytes().decode("utf-8", "replace").replace("\r", ""))
    return r.returncode, wall, text


def main():
    t_start = time.monotonic()
    release = host_release()
    CACHE.mkdir(parents=True, exist_ok=True)
    apt = Apt(release)
    kver = kernel_version(apt)
    log(f"kernel {kver} from {KERNEL_SUITE}")
    kernel_pkg = f"linux-binary-{kver}"
    if apt.show(f"{kernel_pkg}/{KERNEL_SUITE}") is None:
        kernel_pkg = f"linux-image-{kver}"  # before 7.x the image package holds vmlinuz
    kroot = CACHE / f"kernel-{kver}"
    extract(apt.download([f"{kernel_pkg}/{KERNEL_SUITE}"], CACHE / "debs"), kroot)
    kernel = next((p for p in [kroot / f"usr/lib/modules/{kver}/vmlinuz",
                               kroot / f"boot/vmlinuz-{kver}"] if p.is_file()), None)
    if kernel is None:
        sys.exit(f"vm: no vmlinuz in {kernel_pkg}")
    qroot = CACHE / f"qemu-{release}"
    extract(apt.download(qemu_packages(apt, release), CACHE / "debs"), qroot)
    ldd = subprocess.run(["ldd", str(qroot / "usr/bin/qemu-system-x86_64")], capture_output=True,
                         text=True, env=qemu_env(qroot))
    if ldd.returncode != 0 or "not found" in ldd.stdout:
        sys.exit(f"vm: qemu-system-x86_64 cannot run here:\n{ldd.stdout}{ldd.stderr}")
    mods = modules(apt, release, kver)
    t_fetched = time.monotonic()
    follower, init, target = build_binaries()
    work = target / "vm"
    work.mkdir(parents=True, exist_ok=True)
    image = initramfs(follower, init, mods, work)
    t_built = time.monotonic()
    code, wall, text = boot(qroot, kernel, image, work)
    results = []
    verdict = None
    for line in text.splitlines():
        # The guest's output can share a console line with a kernel message or an escape
        # sequence ANSI misses, before it: a marker counts wherever it starts in the line.
        at = min((i for i in (line.find(m) for m in ("VM-RESULT ", "VM-VERDICT ", "VM-ERROR "))
                  if i >= 0), default=0)
        line = line[at:]
        if line.startswith("VM-RESULT "):
            try:
                results.append(json.loads(line[len("VM-RESULT "):]))
            except json.JSONDecodeError:
                results.append({"scenario": "?", "ok": False, "unparsed": line})
            print(line, flush=True)
        elif line.startswith("VM-VERDICT "):
            verdict = line.split()[1]
        elif line.startswith("VM-ERROR "):
            print(line, flush=True)
    # Every scenario the guest runs must report: one whose line never reached the console
    # (a crash mid-scenario, a garbled line) fails the suite like a failed one.
    seen = {r.get("scenario") for r in results}
    for name in EXPECTED_SCENARIOS:
        if name not in seen:
            results.append({"scenario": name, "ok": False, "missing": True})
            print(f"vm: no VM-RESULT line for scenario {name!r}", file=sys.stderr, flush=True)
    summary = {
        "kernel": kver, "qemu_exit": code, "boot_wall_s": round(wall, 2),
        "fetch_s": round(t_fetched - t_start, 2), "build_s": round(t_built - t_fetched, 2),
        "total_s": round(time.monotonic() - t_start, 2), "verdict": verdict,
        "initramfs_mb": round(image.stat().st_size / 1e6, 1),
        "passed": sum(1 for r in results if r.get("ok")),
        "failed": sum(1 for r in results if not r.get("ok")),
    }
    (work / "summary.json").write_text(json.dumps({"summary": summary, "results": results},
                                                  indent=1))
    print("VM-SUMMARY " + json.dumps(summary), flush=True)
    if verdict != "PASS" or summary["failed"]:
        tail = "\n".join(text.splitlines()[-40:])
        print(f"vm: FAILED (verdict {verdict}, qemu exit {code}); console tail:\n{tail}",
              file=sys.stderr)
        print(f"vm: full console in {work / 'console.log'}", file=sys.stderr)
        return 1
    print(f"vm: {summary['passed']} passed, 0 failed", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
