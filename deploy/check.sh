#!/bin/sh
# Checks the deployment files in this folder:
#  1. scan2twin.service: `systemd-analyze verify` when systemd is installed
#     (apt-get install -y systemd), always a parse, the hardening keys and
#     Type=notify, WatchdogSec=, LoadCredential=, MemoryMax=.
#  2. Dockerfile: hadolint when installed, always a parse (known instructions,
#     multi-stage, non-root USER, VOLUME, HEALTHCHECK, the plans' font).
#  3. compose.yml: `docker compose config` when Compose is installed, else a
#     YAML parse (python3-yaml) of its keys, stop_grace_period among them.
#  4. prometheus/alerts.yml: `promtool check rules` and `promtool test rules`
#     when promtool is installed (Debian: prometheus), else a YAML parse;
#     grafana/scan2twin.json: a JSON parse. (tests/deploy_monitoring.rs checks
#     their metric names against a running daemon.)
#  5. scan2twin.toml: the daemon itself starts on it (data in a temporary
#     directory, port 0) — so every section and value is checked by its parser.
# SCAN2TWIN_BIN names the binary (default target/release, else target/debug).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
bin=${SCAN2TWIN_BIN:-}
if [ -z "$bin" ]; then
    for b in "$root/target/release/scan2twin" "$root/target/debug/scan2twin"; do
        [ -x "$b" ] && bin=$b && break
    done
fi
[ -n "$bin" ] && [ -x "$bin" ] || { echo "check.sh: build scan2twin first (or set SCAN2TWIN_BIN)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "check.sh: $*" >&2; exit 1; }

# 1. The systemd unit.
unit=$here/scan2twin.service
awk '
    /^[ \t]*(#|;|$)/ { next }
    /^\[(Unit|Service|Install)\]$/ { next }
    /^[A-Za-z]+=/ { next }
    { printf "scan2twin.service:%d: not a section or Key=value: %s\n", NR, $0; bad = 1 }
    END { exit bad }
' "$unit" || fail "scan2twin.service does not parse"
for key in 'ExecStart=' 'User=scan2twin' 'ProtectSystem=strict' 'ReadWritePaths=/var/lib/scan2twin' \
           'NoNewPrivileges=yes' 'Restart=on-failure' 'WantedBy=multi-user.target' \
           'Type=notify' 'WatchdogSec=' 'LoadCredential=' 'MemoryMax='; do
    grep -q "^$key" "$unit" || fail "scan2twin.service lacks $key"
done
if command -v systemd-analyze >/dev/null 2>&1; then
    # verify wants the ExecStart binary to exist: point it at the one built.
    sed "s#^ExecStart=/usr/local/bin/scan2twin#ExecStart=$bin#" "$unit" > "$tmp/scan2twin.service"
    out=$(SYSTEMD_LOG_LEVEL=warning systemd-analyze verify --man=no "$tmp/scan2twin.service" 2>&1) || {
        echo "$out" >&2; fail "systemd-analyze verify failed"; }
    # verify exits 0 on keys it ignores: an unknown key or a bad value is a failure here.
    if echo "$out" | grep -i -e 'unknown' -e 'ignoring' -e 'failed to parse' -e 'invalid' -e 'missing' >&2; then
        fail "systemd-analyze verify found problems in scan2twin.service"
    fi
    [ -z "$out" ] || echo "$out" >&2
    echo "scan2twin.service: systemd-analyze verify passed"
else
    echo "scan2twin.service: parsed (systemd-analyze not installed)"
fi

# 2. The Dockerfile.
docker=$here/Dockerfile
awk '
    BEGIN { split("FROM RUN CMD LABEL EXPOSE ENV ADD COPY ENTRYPOINT VOLUME USER WORKDIR ARG ONBUILD STOPSIGNAL HEALTHCHECK SHELL", k, " "); for (i in k) known[k[i]] = 1 }
    /^[ \t]*#/ || /^[ \t]*$/ { next }
    cont { cont = ($0 ~ /\\$/); next }
    { word = toupper($1); if (!(word in known)) { printf "Dockerfile:%d: unknown instruction %s\n", NR, $1; bad = 1 }
      if (word == "FROM") froms++
      if (word == "USER") user = $2
      if (word == "VOLUME") volume = 1
      if (word == "HEALTHCHECK") health = 1
      if (NR > 0 && !seen++ && word != "FROM" && word != "ARG") { print "Dockerfile: must start with FROM"; bad = 1 }
      cont = ($0 ~ /\\$/) }
    END {
      if (froms < 2) { print "Dockerfile: not multi-stage"; bad = 1 }
      if (user == "" || user ~ /^(root|0)(:|$)/) { print "Dockerfile: the last USER must not be root"; bad = 1 }
      if (!volume) { print "Dockerfile: no VOLUME for the data directory"; bad = 1 }
      if (!health) { print "Dockerfile: no HEALTHCHECK"; bad = 1 }
      exit bad }
' "$docker" || fail "Dockerfile does not pass"
if command -v hadolint >/dev/null 2>&1; then
    hadolint "$docker" || fail "hadolint failed"
    echo "Dockerfile: hadolint passed"
else
    echo "Dockerfile: parsed (hadolint not installed)"
fi
grep -q 'COPY deploy/scan2twin.toml' "$docker" || fail "the image does not ship deploy/scan2twin.toml"
grep -q 'fonts-dejavu-core' "$docker" || fail "the image has no font for the PNG plans' labels"

# 3. The compose file.
compose=$here/compose.yml
if docker compose version >/dev/null 2>&1; then
    SCAN2TWIN_SERVER_TOKEN=check docker compose -f "$compose" config -q || fail "docker compose config failed"
    echo "compose.yml: docker compose config passed"
elif python3 -c 'import yaml' 2>/dev/null; then
    python3 - "$compose" <<'PY' || fail "compose.yml does not pass"
import sys, yaml
c = yaml.safe_load(open(sys.argv[1]))
s = c["services"]["scan2twin"]
for key in ("build", "stop_grace_period", "environment", "volumes", "healthcheck"):
    assert key in s, f"compose.yml: services.scan2twin has no {key}"
assert s["stop_grace_period"] not in ("", "10s"), "compose.yml: stop_grace_period must cover a scan"
assert "scan2twin-data" in c["volumes"], "compose.yml: no scan2twin-data volume"
PY
    echo "compose.yml: parsed (docker compose not installed)"
else
    grep -q '^ *stop_grace_period:' "$compose" || fail "compose.yml has no stop_grace_period"
    echo "compose.yml: stop_grace_period found (neither docker compose nor python3-yaml installed)"
fi

# 4. The Prometheus rules and the Grafana dashboard.
rules=$here/prometheus/alerts.yml
if command -v promtool >/dev/null 2>&1; then
    promtool check rules "$rules" >/dev/null || fail "promtool check rules failed"
    promtool test rules "$here/prometheus/alerts.test.yml" >/dev/null || fail "promtool test rules failed"
    echo "prometheus/alerts.yml: promtool check rules and test rules passed"
elif python3 -c 'import yaml' 2>/dev/null; then
    python3 -c 'import sys, yaml; g = yaml.safe_load(open(sys.argv[1]))["groups"]; assert all(r["alert"] and r["expr"] for x in g for r in x["rules"])' "$rules" \
        || fail "prometheus/alerts.yml does not parse"
    echo "prometheus/alerts.yml: parsed (promtool not installed)"
fi
if command -v python3 >/dev/null 2>&1; then
    python3 -m json.tool "$here/grafana/scan2twin.json" >/dev/null || fail "grafana/scan2twin.json is not JSON"
    echo "grafana/scan2twin.json: parsed"
fi

# 5. The production config: the daemon starts on it.
: > "$tmp/out"
SCAN2TWIN_DATA_DIR=$tmp/data SCAN2TWIN_SERVER_LISTEN=127.0.0.1:0 SCAN2TWIN_LOG=warn \
    "$bin" --config "$here/scan2twin.toml" serve > "$tmp/out" 2> "$tmp/err" &
pid=$!
n=0
until grep -q '^scan2twin serving http://' "$tmp/out"; do
    if ! kill -0 "$pid" 2>/dev/null; then cat "$tmp/err" >&2; fail "scan2twin.toml: the daemon refused it"; fi
    n=$((n + 1)); [ "$n" -lt 200 ] || { kill "$pid"; fail "scan2twin.toml: the daemon did not start in 20 s"; }
    sleep 0.1
done
kill -TERM "$pid"
wait "$pid" || fail "the daemon did not stop cleanly on SIGTERM"
echo "scan2twin.toml: the daemon starts on it and stops cleanly"
echo "deploy/: all checks passed"
