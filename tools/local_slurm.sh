#!/usr/bin/env bash
# A one-node SLURM cluster with accounting (slurmdbd on MariaDB), started in
# a private state directory, to run nonred through `--profile
# workflow/profiles/slurm` for real. See tools/README.md.
#
#   bash tools/local_slurm.sh install   # apt-get the Debian packages (idempotent)
#   bash tools/local_slurm.sh start     # munged, mariadbd, slurmdbd, slurmctld, slurmd
#   bash tools/local_slurm.sh run       # reduced DAG, then the reduced study, via SLURM
#   bash tools/local_slurm.sh status    # sinfo, squeue, the daemons' PIDs
#   bash tools/local_slurm.sh stop      # stop every daemon `start` started
#   bash tools/local_slurm.sh all       # install, start, run, stop (stop also on failure)
#
# Must run as root (daemons, apt-get), from anywhere: `run` changes to the
# repository root. Everything the script writes goes under $NONRED_SLURM_STATE
# (default /tmp/nonred-slurm), except what Snakemake writes in the repository
# (results/, .snakemake/). No file under /etc is touched, no system service is
# started: each daemon gets its own config, socket, PID and log file there, and
# every client command finds the cluster through SLURM_CONF.
set -euo pipefail

# ---------------------------------------------------------------- settings
STATE=${NONRED_SLURM_STATE:-/tmp/nonred-slurm}
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
PYTHON=${NONRED_PYTHON:-$REPO/.venv/bin/python}       # the venv with snakemake + the slurm plugin
[[ -x $PYTHON ]] || PYTHON=/work/main/.venv/bin/python # this machine's shared venv
CLUSTER=nonred
PARTITION=debug
ACCOUNT=nonred
NODE=$(hostname -s)
DB_PORT=${NONRED_SLURM_DB_PORT:-3307}           # MariaDB (TCP, 127.0.0.1 only)
DBD_PORT=${NONRED_SLURM_DBD_PORT:-6819}
CTLD_PORT=${NONRED_SLURM_CTLD_PORT:-6817}
SLURMD_PORT=${NONRED_SLURM_SLURMD_PORT:-6818}
DB_PASS=nonred-local                            # a throwaway cluster on 127.0.0.1
TARGETS=${NONRED_SLURM_TARGETS:-"default study"} # `default` = Snakemake's default target
PACKAGES=(munge mariadb-server mariadb-client slurm-wlm slurmdbd slurm-client)

MUNGE_SOCK=$STATE/munge/munge.socket.2
DB_SOCK=$STATE/mariadb/mysqld.sock
export SLURM_CONF=$STATE/etc/slurm.conf

log() { printf '[local_slurm %(%H:%M:%S)T] %s\n' -1 "$*" >&2; }
die() { log "ERROR: $*"; exit 1; }

# wait_for SECONDS DESCRIPTION COMMAND...: poll COMMAND once a second
wait_for() {
    local timeout=$1 what=$2
    shift 2
    local i
    for ((i = 0; i < timeout; i++)); do
        if "$@" >/dev/null 2>&1; then return 0; fi
        sleep 1
    done
    die "timed out after ${timeout}s waiting for $what"
}

# pid_alive PIDFILE: the process named in PIDFILE is running
pid_alive() { [[ -s $1 ]] && kill -0 "$(cat "$1")" 2>/dev/null; }

# ---------------------------------------------------------------- install
cmd_install() {
    [[ $EUID -eq 0 ]] || die "run as root"
    local missing=() p
    for p in "${PACKAGES[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    if ((${#missing[@]})); then
        log "apt-get install ${missing[*]}"
        # Debian starts no services in a container without systemd; with
        # systemd, the packaged services may start: `stop` leaves those alone.
        DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
    else
        log "packages present: ${PACKAGES[*]}"
    fi
}

# ---------------------------------------------------------------- start
# Each start_* function is idempotent: it returns if its daemon runs already.

start_munge() {
    pid_alive "$STATE/munge/munged.pid" && return 0
    install -d -o munge -g munge -m 700 "$STATE/munge"
    if [[ ! -s $STATE/munge/munge.key ]]; then
        mungekey --create --keyfile="$STATE/munge/munge.key" --force
        chown munge:munge "$STATE/munge/munge.key"
        chmod 400 "$STATE/munge/munge.key"
    fi
    # The socket directory must be reachable (not listable) by the slurm user.
    chmod 711 "$STATE/munge"
    log "starting munged"
    runuser -u munge -- munged --socket="$MUNGE_SOCK" --key-file="$STATE/munge/munge.key" \
        --pid-file="$STATE/munge/munged.pid" --log-file="$STATE/munge/munged.log" \
        --seed-file="$STATE/munge/munged.seed"
    wait_for 20 munged munge --socket="$MUNGE_SOCK" -n
}

# db_sql [ARGS]: the mariadb client as the database's root (socket authentication)
# shellcheck disable=SC2120
db_sql() { mariadb --no-defaults --socket="$DB_SOCK" -u root "$@"; }

start_mariadb() {
    pid_alive "$STATE/mariadb/mariadbd.pid" && return 0
    install -d -o mysql -g mysql -m 755 "$STATE/mariadb"
    if [[ ! -d $STATE/mariadb/data/mysql ]]; then
        log "initialising MariaDB in $STATE/mariadb/data"
        mariadb-install-db --no-defaults --user=mysql --datadir="$STATE/mariadb/data" \
            --auth-root-authentication-method=socket --skip-test-db >"$STATE/mariadb/install.log" 2>&1 \
            || { cat "$STATE/mariadb/install.log" >&2; die "mariadb-install-db failed"; }
    fi
    log "starting mariadbd on 127.0.0.1:$DB_PORT"
    # --no-defaults: none of /etc/mysql is read; the settings slurmdbd
    # recommends (innodb buffer and lock timeout) are given here.
    setsid mariadbd --no-defaults --user=mysql --datadir="$STATE/mariadb/data" \
        --socket="$DB_SOCK" --port="$DB_PORT" --bind-address=127.0.0.1 \
        --pid-file="$STATE/mariadb/mariadbd.pid" --log-error="$STATE/mariadb/mariadbd.log" \
        --innodb-buffer-pool-size=128M --innodb-lock-wait-timeout=900 \
        </dev/null >/dev/null 2>&1 &
    wait_for 60 mariadbd db_sql -e "SELECT 1"
    # shellcheck disable=SC2119
    db_sql <<SQL
CREATE DATABASE IF NOT EXISTS slurm_acct_db;
CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY '$DB_PASS';
CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY '$DB_PASS';
GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';
GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost';
FLUSH PRIVILEGES;
SQL
}

write_configs() {
    local cpus mem_mb
    cpus=$(nproc)
    mem_mb=$(free -m | awk '/^Mem:/ {print $2}')
    mem_mb=$((mem_mb * 95 / 100))     # slurmd refuses a node that reports less than RealMemory
    install -d -m 755 "$STATE/etc" "$STATE/log"
    install -d -o slurm -g slurm -m 755 "$STATE/ctld" "$STATE/dbd" "$STATE/log/slurm"
    install -d -m 755 "$STATE/slurmd"

    # slurmdbd.conf holds the database password: mode 600, owned by SlurmUser.
    install -o slurm -g slurm -m 600 /dev/null "$STATE/etc/slurmdbd.conf"
    cat >"$STATE/etc/slurmdbd.conf" <<EOF
# written by tools/local_slurm.sh
AuthType=auth/munge
AuthInfo=socket=$MUNGE_SOCK
DbdHost=localhost
DbdPort=$DBD_PORT
SlurmUser=slurm
PidFile=$STATE/dbd/slurmdbd.pid
LogFile=$STATE/log/slurm/slurmdbd.log
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=$DB_PORT
StorageUser=slurm
StoragePass=$DB_PASS
StorageLoc=slurm_acct_db
EOF

    cat >"$SLURM_CONF" <<EOF
# written by tools/local_slurm.sh: one node, $cpus CPUs, $mem_mb MB
ClusterName=$CLUSTER
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
AuthType=auth/munge
AuthInfo=socket=$MUNGE_SOCK
SlurmUser=slurm
SlurmdUser=root
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/slurmd
SlurmctldPidFile=$STATE/ctld/slurmctld.pid
SlurmdPidFile=$STATE/slurmd/slurmd.pid
SlurmctldLogFile=$STATE/log/slurm/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
MailProg=/bin/true
ReturnToService=2
# no cgroups in a container: processes tracked by parent pid, no task binding
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
# accounting through slurmdbd, as on real clusters: sacct then answers
# from the database and the executor plugin sees every job finish
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStoragePort=$DBD_PORT
# with accounting_storage/slurmdbd this names the munge socket for the
# connection to slurmdbd (AuthInfo above is for the other messages)
AccountingStoragePass=$MUNGE_SOCK
JobAcctGatherType=jobacct_gather/linux
# keep the plugin's --comment (rule_<name>_wildcards_...) for sacct's Comment
AccountingStoreFlags=job_comment
JobAcctGatherFrequency=30
JobCompType=jobcomp/none
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=$PARTITION Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
    chmod 644 "$SLURM_CONF"

    # snakemake-executor-plugin-slurm-jobstep (0.6.1) removes every SLURM_*
    # variable but the job's identity before it calls `srun` inside the job,
    # SLURM_CONF included; srun then looks for /etc/slurm/slurm.conf or a DNS
    # SRV record and fails. Real clusters have /etc/slurm/slurm.conf; here an
    # srun first on the jobs' PATH (`run` puts $STATE/bin there) sets it back.
    install -d -m 755 "$STATE/bin"
    printf '#!/bin/sh\n# written by tools/local_slurm.sh\nSLURM_CONF=%s exec %s "$@"\n' \
        "$SLURM_CONF" "$(command -v srun)" >"$STATE/bin/srun"
    chmod 755 "$STATE/bin/srun"
}

start_slurmdbd() {
    pid_alive "$STATE/dbd/slurmdbd.pid" && return 0
    log "starting slurmdbd on port $DBD_PORT"
    # slurmdbd reads slurmdbd.conf from the directory of $SLURM_CONF
    slurmdbd
    wait_for 60 slurmdbd sacctmgr -n list cluster
}

register_accounts() {
    # sacctmgr -i: no confirmation prompt; an existing entry is left as is.
    if ! sacctmgr -n -P list cluster format=cluster | grep -qx "$CLUSTER"; then
        sacctmgr -i add cluster "$CLUSTER" >/dev/null
    fi
    if ! sacctmgr -n -P list account format=account | grep -qx "$ACCOUNT"; then
        sacctmgr -i add account "$ACCOUNT" cluster="$CLUSTER" description="nonred local" organization=nonred >/dev/null
    fi
    local user
    user=$(id -un)
    # root already has an association with account `root` (made with the
    # cluster); the user gets one with $ACCOUNT too, as its default account
    if ! sacctmgr -n -P list assoc user="$user" account="$ACCOUNT" format=user | grep -qx "$user"; then
        sacctmgr -i add user "$user" account="$ACCOUNT" cluster="$CLUSTER" >/dev/null
    fi
    sacctmgr -i modify user where name="$user" set defaultaccount="$ACCOUNT" >/dev/null || true
    log "accounting: cluster $CLUSTER, account $ACCOUNT, user $user"
}

start_slurmctld() {
    pid_alive "$STATE/ctld/slurmctld.pid" && return 0
    log "starting slurmctld on port $CTLD_PORT"
    slurmctld -f "$SLURM_CONF"
    wait_for 60 slurmctld scontrol ping
}

start_slurmd() {
    pid_alive "$STATE/slurmd/slurmd.pid" && return 0
    log "starting slurmd for node $NODE"
    slurmd -f "$SLURM_CONF"
    node_idle() { [[ $(sinfo -h -n "$NODE" -o %t) == idle ]]; }
    wait_for 60 "node $NODE idle" node_idle
}

cmd_start() {
    [[ $EUID -eq 0 ]] || die "run as root"
    install -d -m 755 "$STATE"
    start_munge
    start_mariadb
    write_configs
    start_slurmdbd
    register_accounts
    start_slurmctld
    start_slurmd
    sinfo
    log "cluster up; use it from a shell with: export SLURM_CONF=$SLURM_CONF"
}

# ---------------------------------------------------------------- run
run_target() {
    local target=$1 args=()
    [[ $target == default ]] || args+=("$target")
    log "snakemake --profile workflow/profiles/slurm ${args[*]:-(default target)}"
    local t0=$SECONDS
    # --cores: the node's CPUs cap what one group job asks for (Snakemake
    # sums the CPUs of group members run side by side; a request beyond the
    # node's CPUs would stay pending for ever). No account restriction: the
    # plugin finds the user's default account with sacctmgr.
    # sbatch --export=ALL hands this environment to the jobs: PYTHONPATH (this
    # checkout's src/ first), PATH (the srun wrapper), SLURM_CONF; the jobs run
    # the same interpreter ($PYTHON, Snakemake's sys.executable).
    (cd "$REPO" && PATH=$STATE/bin:$PATH PYTHONPATH=$REPO/src${PYTHONPATH:+:$PYTHONPATH} "$PYTHON" -m snakemake \
        --profile workflow/profiles/slurm --configfile config/ci.yaml \
        --cores "$(nproc)" "${args[@]}") 2>&1 | tee "$STATE/log/snakemake_$target.log"
    log "target $target: $((SECONDS - t0)) s"
}

cmd_run() {
    if [[ ! -f $SLURM_CONF ]] || ! scontrol ping >/dev/null 2>&1; then
        die "cluster not running: $0 start"
    fi
    "$PYTHON" -c "import snakemake_executor_plugin_slurm" || die "$PYTHON lacks snakemake-executor-plugin-slurm"
    cd "$REPO"
    # From scratch: remove the results Snakemake wrote before (the tracked
    # README stays) and the SLURM logs of earlier runs.
    log "removing $REPO/results/* (but results/README.md) and .snakemake/slurm_logs"
    find results -mindepth 1 -maxdepth 1 ! -name README.md -exec rm -rf {} +
    rm -rf .snakemake/slurm_logs
    local start t0=$SECONDS target
    start=$(date +%Y-%m-%dT%H:%M:%S)
    for target in $TARGETS; do
        run_target "$target"
    done
    log "all targets done in $((SECONDS - t0)) s"
    summary "$start"
}

# summary START: sacct of the jobs since START, and a count by state
summary() {
    local start=$1
    log "sacct: jobs since $start"
    sacct -X -S "$start" -E now --format=JobID,Comment%64,Account,AllocCPUS,ReqMem,State,ExitCode,Elapsed
    log "job states"
    sacct -X -n -P -S "$start" -E now --format=State | sort | uniq -c
    local bad
    bad=$(sacct -X -n -P -S "$start" -E now --format=State | grep -vcx COMPLETED || true)
    ((bad == 0)) || die "$bad job(s) not COMPLETED"
}

# ---------------------------------------------------------------- stop
# stop_pidfile NAME PIDFILE: TERM the process, wait, then KILL it
stop_pidfile() {
    local name=$1 pidfile=$2 pid i
    pid_alive "$pidfile" || return 0
    pid=$(cat "$pidfile")
    log "stopping $name (pid $pid)"
    kill "$pid"
    for ((i = 0; i < 30; i++)); do
        kill -0 "$pid" 2>/dev/null || return 0
        sleep 1
    done
    log "$name did not stop in 30 s: kill -9 $pid"
    kill -9 "$pid" 2>/dev/null || true
}

cmd_stop() {
    # Jobs first, so no slurmstepd outlives slurmd.
    if pid_alive "$STATE/ctld/slurmctld.pid" && [[ -n $(squeue -h -o %i 2>/dev/null) ]]; then
        log "cancelling the cluster's jobs"
        scancel --cluster="$CLUSTER" --full --user="$(id -un)" || true
        local i
        for ((i = 0; i < 30; i++)); do
            [[ -z $(squeue -h -o %i 2>/dev/null) ]] && break
            sleep 1
        done
    fi
    stop_pidfile slurmd "$STATE/slurmd/slurmd.pid"
    stop_pidfile slurmctld "$STATE/ctld/slurmctld.pid"
    stop_pidfile slurmdbd "$STATE/dbd/slurmdbd.pid"
    stop_pidfile mariadbd "$STATE/mariadb/mariadbd.pid"
    stop_pidfile munged "$STATE/munge/munged.pid"
    local left
    left=$(pgrep -x slurmstepd || true)
    [[ -z $left ]] || log "warning: slurmstepd still running (pids $left); not ours to kill by name"
    log "stopped (state kept in $STATE; rm -rf it for a fresh cluster)"
}

cmd_status() {
    local d
    for d in munge/munged mariadb/mariadbd dbd/slurmdbd ctld/slurmctld slurmd/slurmd; do
        if pid_alive "$STATE/$d.pid"; then
            echo "${d#*/}: running, pid $(cat "$STATE/$d.pid")"
        else
            echo "${d#*/}: stopped"
        fi
    done
    if pid_alive "$STATE/ctld/slurmctld.pid"; then sinfo; squeue; fi
}

# on_exit: the EXIT trap of `all`: stop the cluster, keep the exit status
on_exit() {
    local rc=$?
    trap - EXIT
    cmd_stop || true
    log "all: exit $rc after $SECONDS s"
    exit "$rc"
}

cmd_all() {
    cmd_install
    # stop on every exit, failed or not; SECONDS counts from the script's start
    trap on_exit EXIT
    trap 'exit 130' INT TERM    # turn a signal into an exit, so on_exit runs
    cmd_start
    cmd_run
}

case ${1:-} in
    install) cmd_install ;;
    start) cmd_start ;;
    run) cmd_run ;;
    stop) cmd_stop ;;
    status) cmd_status ;;
    all) cmd_all ;;
    *)
        sed -n '2,12p' "$0" >&2
        exit 2
        ;;
esac
