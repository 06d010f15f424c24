# SPDX-License-Identifier: MIT
"""A private single-node Slurm cluster (munged + slurmctld + slurmd) for tests, in one directory.

    with SlurmCluster(tmpdir) as cluster:
        job = cluster.sbatch(script)
        tasks = cluster.wait_job(job, timeout=120)   # {task_id: {"state": ..., "exit_code": "0:0"}}

Everything lives under tmpdir: the munge key, socket and seed, slurm.conf, the state and spool
directories, pid and log files. The daemons run in the foreground as children of this process, on
free TCP ports, and are stopped by their PIDs on exit (SIGTERM, SIGKILL after a deadline); any
process left behind that carries this cluster's marker in its environment (slurmstepd, batch
scripts) is killed too. No systemd, no /etc/slurm, no /etc/munge. A daemon that does not come up
raises SlurmStartError with the tail of its log.

`python3 slurm_cluster.py` is a self-check: a 4-task array job (throttled to 2) on a fresh cluster.
"""
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

TERMINAL_STATES = {"COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY",
                   "BOOT_FAIL", "DEADLINE", "PREEMPTED", "REVOKED", "SPECIAL_EXIT"}
DAEMONS = ("munged", "slurmctld", "slurmd")
UNIX_PATH_MAX = 100  # sun_path is 108 bytes; keep a margin for the names slurmd appends


class SlurmStartError(RuntimeError):
    """A daemon did not start, or the node did not become idle in time; the message says why."""


def _free_ports(n):
    """n distinct TCP ports that were free a moment ago (bound to port 0, then released)."""
    socks = []
    try:
        for _ in range(n):
            s = socket.socket()
            s.bind(("", 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def _tail(path, lines=30):
    try:
        with open(path, errors="replace") as f:
            return "".join(f.readlines()[-lines:])
    except OSError as e:
        return f"(no log: {e})\n"


def _which(name):
    for d in ("/usr/sbin", "/usr/bin", "/sbin", "/bin"):
        p = os.path.join(d, name)
        if os.access(p, os.X_OK):
            return p
    return shutil.which(name)


def parse_scontrol_records(text):
    """`scontrol -o show job` output (one record a line) -> list of dicts. A value with spaces
    (a command line, a reason) keeps the words that follow it up to the next KEY=."""
    records = []
    for line in text.splitlines():
        if not line.strip():
            continue
        rec, key = {}, None
        for word in line.split(" "):
            m = re.match(r"^([A-Za-z][A-Za-z0-9_:/]*)=(.*)$", word)
            if m:
                key = m.group(1)
                rec[key] = m.group(2)
            elif key is not None:
                rec[key] += " " + word
        records.append(rec)
    return records


class SlurmCluster:
    def __init__(self, tmpdir, cpus=None, start_timeout=60.0, stop_timeout=15.0):
        self.dir = os.path.abspath(tmpdir)
        self.cpus = cpus or os.cpu_count() or 1
        self.start_timeout = start_timeout
        self.stop_timeout = stop_timeout
        self.host = socket.gethostname().split(".")[0]
        self.conf = os.path.join(self.dir, "slurm.conf")
        self.marker = f"HIL_SLURM_CLUSTER={self.dir}"
        # Unix sockets (munge's; slurmd's per-step sockets in its spool directory) need short paths.
        self._short_dir = None
        self.run_dir = self.dir
        if len(os.path.join(self.dir, "spool", self.host + "_4294967295.4294967295")) > UNIX_PATH_MAX:
            self._short_dir = tempfile.mkdtemp(prefix="slurm-")
            self.run_dir = self._short_dir
        self.munge_socket = os.path.join(self.run_dir, "munge.socket")
        self.spool = os.path.join(self.run_dir, "spool")
        self.state = os.path.join(self.dir, "state")
        self.procs = {}  # name -> Popen, in start order
        self.timings = {}
        self.env = dict(os.environ)
        self.env["SLURM_CONF"] = self.conf
        self.env["HIL_SLURM_CLUSTER"] = self.dir  # marks every process of this cluster (see _sweep)
        for k in [k for k in self.env if k.startswith(("SLURM_", "SBATCH_", "SQUEUE_", "SINFO_"))]:
            if k != "SLURM_CONF":
                del self.env[k]  # an outer Slurm job's settings must not leak into ours

    # ---- lifecycle -----------------------------------------------------------------------

    def __enter__(self):
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc):
        self.stop()

    def log_path(self, name):
        return os.path.join(self.dir, f"{name}.log")

    def start(self):
        t0 = time.monotonic()
        for tool in DAEMONS + ("mungekey", "sinfo", "sbatch", "scontrol", "squeue"):
            if not _which(tool):
                raise SlurmStartError(f"{tool} not found: install slurmctld slurmd slurm-client munge "
                                      "(scripts/setup.sh)")
        os.makedirs(self.dir, exist_ok=True)
        for d in (self.state, self.spool):
            os.makedirs(d, exist_ok=True)
        self._start_munge()
        self.timings["munged"] = time.monotonic() - t0
        for attempt in range(3):
            t1 = time.monotonic()
            self.ctld_port, self.slurmd_port = _free_ports(2)
            self._write_conf()
            try:
                self._start_daemon("slurmctld", [_which("slurmctld"), "-D", "-f", self.conf],
                                   ready=self._ctld_responds)
                self.timings["slurmctld"] = time.monotonic() - t1
                t2 = time.monotonic()
                self._start_daemon("slurmd", [_which("slurmd"), "-D", "-f", self.conf, "-N", self.host],
                                   ready=self._node_idle)
                self.timings["slurmd"] = time.monotonic() - t2
                break
            except SlurmStartError as e:
                # A port taken between choosing it and binding it: choose again (bounded).
                if "Address already in use" not in str(e) or attempt == 2:
                    raise
                self._stop_daemons(("slurmd", "slurmctld"))
        self.timings["start"] = time.monotonic() - t0

    def _start_munge(self):
        key = os.path.join(self.dir, "munge.key")
        if not os.path.exists(key):
            r = subprocess.run([_which("mungekey"), "--create", "--keyfile", key], capture_output=True,
                               text=True)
            if r.returncode != 0:
                raise SlurmStartError(f"mungekey failed ({r.returncode}): {r.stderr}")
        os.chmod(key, 0o400)  # munged refuses a key readable by others
        cmd = [_which("munged"), "--foreground", "--force", f"--socket={self.munge_socket}",
               f"--key-file={key}", f"--pid-file={os.path.join(self.dir, 'munged.pid')}",
               f"--log-file={self.log_path('munged')}", f"--seed-file={os.path.join(self.dir, 'munged.seed')}"]
        self._start_daemon("munged", cmd, ready=self._munge_responds)

    def _start_daemon(self, name, cmd, ready):
        out = open(os.path.join(self.dir, f"{name}.out"), "ab")
        try:
            proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
                                    env=self.env, cwd=self.dir, start_new_session=True)
        finally:
            out.close()
        self.procs[name] = proc
        deadline = time.monotonic() + self.start_timeout
        delay = 0.05
        while True:
            if proc.poll() is not None:
                raise SlurmStartError(f"{name} exited with {proc.returncode} while starting\n"
                                      + self._logs(name))
            why = ready()
            if why is None:
                return
            if time.monotonic() > deadline:
                raise SlurmStartError(f"{name} not ready after {self.start_timeout:.0f} s: {why}\n"
                                      + self._logs(name))
            time.sleep(delay)
            delay = min(delay * 1.5, 0.5)

    def _logs(self, name):
        text = ""
        for path in (self.log_path(name), os.path.join(self.dir, f"{name}.out")):
            if os.path.exists(path) and os.path.getsize(path):
                text += f"--- {path} (tail) ---\n" + _tail(path)
        return text or f"({name} wrote no log)\n"

    def _munge_responds(self):
        if not os.path.exists(self.munge_socket):
            return "no socket yet"
        enc = subprocess.run(["munge", f"--socket={self.munge_socket}", "-n"], capture_output=True)
        if enc.returncode != 0:
            return enc.stderr.decode(errors="replace").strip()
        dec = subprocess.run(["unmunge", f"--socket={self.munge_socket}"], input=enc.stdout,
                             capture_output=True)
        return None if dec.returncode == 0 else dec.stderr.decode(errors="replace").strip()

    def _ctld_responds(self):
        r = self.run(["scontrol", "ping"], timeout=20)
        return None if r.returncode == 0 and "UP" in r.stdout else (r.stdout + r.stderr).strip()

    def _node_idle(self):
        r = self.run(["sinfo", "--noheader", "--Node", "-o", "%N %T"], timeout=20)
        if r.returncode != 0:
            return r.stderr.strip()
        states = dict(line.split() for line in r.stdout.splitlines() if line.strip())
        state = states.get(self.host, "missing")
        return None if state.rstrip("*") == "idle" else f"node {self.host} is {state}"

    def _write_conf(self):
        d = self.dir
        with open(os.path.join(d, "plugstack.conf"), "w"):
            pass  # no SPANK plugins: do not read /etc/slurm/plugstack.conf
        lines = [
            "ClusterName=hiltest",
            f"SlurmctldHost={self.host}",
            "SlurmUser=root",
            "SlurmdUser=root",
            f"SlurmctldPort={self.ctld_port}",
            f"SlurmdPort={self.slurmd_port}",
            "AuthType=auth/munge",
            "CredType=cred/munge",
            f"AuthInfo=socket={self.munge_socket}",
            "ProctrackType=proctrack/linuxproc",
            "TaskPlugin=task/none",
            "JobAcctGatherType=jobacct_gather/none",
            "AccountingStorageType=accounting_storage/none",
            "JobCompType=jobcomp/none",
            "SelectType=select/cons_tres",
            "SelectTypeParameters=CR_Core",
            "SchedulerType=sched/backfill",
            "MpiDefault=none",
            "MailProg=/bin/true",
            "ReturnToService=2",
            "MaxArraySize=100001",
            "MaxJobCount=200000",
            "MinJobAge=3600",  # finished jobs stay visible to scontrol (no slurmdbd, no sacct)
            "KillWait=5",
            f"PlugStackConfig={os.path.join(d, 'plugstack.conf')}",
            f"StateSaveLocation={self.state}",
            f"SlurmdSpoolDir={self.spool}",
            f"SlurmctldPidFile={os.path.join(d, 'slurmctld.pid')}",
            f"SlurmdPidFile={os.path.join(d, 'slurmd.pid')}",
            f"SlurmctldLogFile={self.log_path('slurmctld')}",
            f"SlurmdLogFile={self.log_path('slurmd')}",
            "SlurmctldDebug=info",
            "SlurmdDebug=info",
            f"NodeName={self.host} NodeAddr=127.0.0.1 CPUs={self.cpus} State=UNKNOWN",
            "PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP",
        ]
        with open(self.conf, "w") as f:
            f.write("# Generated by tests/integration/slurm_cluster.py\n" + "\n".join(lines) + "\n")

    def stop(self):
        t0 = time.monotonic()
        self._cancel_jobs()
        self._stop_daemons(tuple(reversed(list(self.procs))))
        self._sweep()
        if self._short_dir:
            shutil.rmtree(self._short_dir, ignore_errors=True)
            self._short_dir = None
        self.timings["stop"] = time.monotonic() - t0

    def _cancel_jobs(self):
        """Cancels jobs still queued or running (Slurm signals their steps), waiting a bounded time."""
        if "slurmctld" not in self.procs or self.procs["slurmctld"].poll() is not None:
            return
        try:
            r = self.run(["squeue", "--noheader", "-o", "%A"], timeout=10)
            jobs = sorted(set(r.stdout.split())) if r.returncode == 0 else []
            if not jobs:
                return
            self.run(["scancel", *jobs], timeout=10)
            deadline = time.monotonic() + self.stop_timeout
            while time.monotonic() < deadline:
                r = self.run(["squeue", "--noheader", "-o", "%A"], timeout=10)
                if r.returncode != 0 or not r.stdout.strip():
                    return
                time.sleep(0.1)
        except subprocess.TimeoutExpired:
            pass  # the sweep below ends what is left

    def _stop_daemons(self, names):
        for name in names:
            proc = self.procs.pop(name, None)
            if proc is None:
                continue
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=self.stop_timeout)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()

    def _marked_pids(self):
        needle = self.marker.encode() + b"\0"
        pids = []
        for entry in os.listdir("/proc"):
            if not entry.isdigit() or int(entry) == os.getpid():
                continue
            try:
                with open(f"/proc/{entry}/environ", "rb") as f:
                    env = b"\0" + f.read() + b"\0"
            except OSError:
                continue
            if b"\0" + needle in env:
                pids.append(int(entry))
        return pids

    def _sweep(self):
        """Kills what the daemons left (slurmstepd, job scripts): processes with our marker."""
        pids = self._marked_pids()
        if not pids:
            return
        for sig in (signal.SIGTERM, signal.SIGKILL):
            for pid in pids:
                try:
                    os.kill(pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + 2  # slurmstepd ignores SIGTERM: SIGKILL soon after
            while time.monotonic() < deadline:
                pids = [p for p in self._marked_pids() if not _is_zombie(p)]
                if not pids:
                    return
                time.sleep(0.05)

    # ---- clients ---------------------------------------------------------------------------

    def run(self, args, timeout=60, check=False, cwd=None):
        """A Slurm client command (sbatch, squeue, scontrol, ...) against this cluster."""
        r = subprocess.run(list(args), capture_output=True, text=True, timeout=timeout, env=self.env, cwd=cwd)
        if check and r.returncode != 0:
            raise RuntimeError(f"{' '.join(args)} exited {r.returncode}: {r.stdout}{r.stderr}")
        return r

    def sbatch(self, script_path, *extra, cwd=None):
        """Submits a batch script; returns the job id (a string, as Slurm prints it)."""
        r = self.run(["sbatch", "--parsable", *extra, script_path], check=True,
                     cwd=cwd or os.path.dirname(os.path.abspath(script_path)))
        return r.stdout.strip().split(";")[0]

    def job_records(self, job_id):
        r = self.run(["scontrol", "-o", "show", "job", str(job_id)], check=True)
        return parse_scontrol_records(r.stdout)

    def wait_job(self, job_id, timeout=300.0, poll=0.25):
        """Polls until every task of the job (every array task) has ended. Returns
        {array_task_id (int; None for a plain job): {"state": "COMPLETED", "exit_code": "0:0",
        "job_id": "12"}}. Raises TimeoutError with the last records on the deadline."""
        deadline = time.monotonic() + timeout
        while True:
            recs = self.job_records(job_id)
            if recs and all(r.get("JobState") in TERMINAL_STATES for r in recs):
                result = {}
                for r in recs:
                    tid = r.get("ArrayTaskId")
                    if tid is not None and not tid.isdigit():
                        break  # a pending remainder of the array: not done after all
                    result[int(tid) if tid is not None else None] = {
                        "state": r["JobState"], "exit_code": r.get("ExitCode"), "job_id": r.get("JobId")}
                else:
                    return dict(sorted(result.items(), key=lambda kv: -1 if kv[0] is None else kv[0]))
            if time.monotonic() > deadline:
                summary = "\n".join(f"{r.get('JobId')} task {r.get('ArrayTaskId')}: {r.get('JobState')} "
                                    f"{r.get('Reason')}" for r in recs)
                raise TimeoutError(f"job {job_id} not finished after {timeout:.0f} s:\n{summary}")
            time.sleep(poll)


def _is_zombie(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except (OSError, IndexError):
        return True


def _self_check():
    t_all = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="slurm-selfcheck-") as tmp:
        cluster = SlurmCluster(os.path.join(tmp, "cluster"))
        with cluster:
            print(f"cluster up in {cluster.timings['start']:.2f} s (munged {cluster.timings['munged']:.2f}, "
                  f"slurmctld {cluster.timings['slurmctld']:.2f}, slurmd {cluster.timings['slurmd']:.2f}); "
                  f"ports ctld {cluster.ctld_port} slurmd {cluster.slurmd_port}")
            out = os.path.join(tmp, "out")
            os.makedirs(out)
            script = os.path.join(tmp, "array.sbatch")
            with open(script, "w") as f:
                f.write("#!/bin/sh\n"
                        "#SBATCH --array=0-3%2\n"
                        f"#SBATCH --output={out}/%A_%a.log\n"
                        "#SBATCH --time=5\n"
                        f'echo "$SLURM_ARRAY_TASK_ID" > "{out}/task_$SLURM_ARRAY_TASK_ID.txt"\n'
                        '[ "$SLURM_ARRAY_TASK_ID" = 2 ] && exit 1\n'
                        "exit 0\n")
            t = time.monotonic()
            job = cluster.sbatch(script)
            tasks = cluster.wait_job(job, timeout=120)
            t_job = time.monotonic() - t
            expected = {i: ("FAILED", "1:0") if i == 2 else ("COMPLETED", "0:0") for i in range(4)}
            got = {i: (v["state"], v["exit_code"]) for i, v in tasks.items()}
            problems = []
            if got != expected:
                problems.append(f"states {got}, expected {expected}")
            for i in range(4):
                p = os.path.join(out, f"task_{i}.txt")
                if not os.path.exists(p) or open(p).read().strip() != str(i):
                    problems.append(f"{p} missing or wrong")
                if not os.path.exists(os.path.join(out, f"{job}_{i}.log")):
                    problems.append(f"log {job}_{i}.log missing")
            print(f"job {job}: {got} in {t_job:.2f} s ({t_job / 4:.2f} s per task, throttle 2)")
        left = cluster._marked_pids()
        print(f"cluster stopped in {cluster.timings['stop']:.2f} s; processes left: {left or 'none'}")
        if left:
            problems.append(f"processes left behind: {left}")
    print(f"total {time.monotonic() - t_all:.2f} s")
    if problems:
        print("FAILED:\n  " + "\n  ".join(problems))
        return 1
    print("OK")
    return 0


if __name__ == "__main__":
    sys.exit(_self_check())
