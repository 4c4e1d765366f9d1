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
#  6. The fleet (fleet/, k8s/): deploy/check_fleet.py (with target/deploy-pyenv's
#     packages when .ci/run made it, strictly; else what the machine's python3
#     has); `caddy validate` of fleet/Caddyfile when Caddy is installed (Debian:
#     caddy), for each form of SCAN2TWIN_TLS (Caddy's own CA, ACME, certificate
#     files: `caddy adapt`, the files being absent); then the daemon starts on
#     fleet/scan2twin.toml and fleet/worker.toml, their folders and password file
#     moved into a temporary directory, the store on SQLite (SCAN2TWIN_STORE_URL,
#     the variable Kubernetes sets it with).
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
# starts NAME CONFIG [VAR=VALUE…]: the daemon serves on CONFIG (data in $tmp/data,
# port 0, the variables given), then stops cleanly on SIGTERM.
starts() {
    name=$1 config=$2
    shift 2
    : > "$tmp/out"
    env SCAN2TWIN_DATA_DIR="$tmp/data" SCAN2TWIN_SERVER_LISTEN=127.0.0.1:0 SCAN2TWIN_LOG=warn "$@" \
        "$bin" --config "$config" serve > "$tmp/out" 2> "$tmp/err" &
    pid=$!
    n=0
    until grep -q '^scan2twin serving http://' "$tmp/out"; do
        if ! kill -0 "$pid" 2>/dev/null; then cat "$tmp/err" >&2; fail "$name: the daemon refused it"; fi
        n=$((n + 1)); [ "$n" -lt 200 ] || { kill "$pid"; fail "$name: the daemon did not start in 20 s"; }
        sleep 0.1
    done
    kill -TERM "$pid"
    wait "$pid" || fail "$name: the daemon did not stop cleanly on SIGTERM"
    rm -rf "$tmp/data"
    echo "$name: the daemon starts on it and stops cleanly"
}
starts scan2twin.toml "$here/scan2twin.toml"

# 6. The fleet: its files (check_fleet.py), then both daemons' configs.
py=python3
strict=
if [ -x "$root/target/deploy-pyenv/bin/python3" ]; then
    py=$root/target/deploy-pyenv/bin/python3 strict=--require
fi
if "$py" -c 'import yaml' 2>/dev/null; then
    "$py" "$here/check_fleet.py" $strict || fail "the fleet's files do not pass (deploy/check_fleet.py)"
else
    echo "fleet/, k8s/: not checked here (no PyYAML: .ci/run runs deploy/check_fleet.py)"
fi
if command -v caddy >/dev/null 2>&1; then
    caddy_env="HOME=$tmp XDG_DATA_HOME=$tmp XDG_CONFIG_HOME=$tmp SCAN2TWIN_DOMAIN=twin.example.invalid"
    for verb_tls in "validate internal" "validate ops@example.invalid" "adapt /certs/cert.pem /certs/key.pem"; do
        verb=${verb_tls%% *}
        # shellcheck disable=SC2086 # caddy_env is words on purpose
        env $caddy_env SCAN2TWIN_TLS="${verb_tls#* }" caddy "$verb" --config "$here/fleet/Caddyfile" \
            --adapter caddyfile > "$tmp/caddy.out" 2>&1 || { cat "$tmp/caddy.out" >&2; fail "fleet/Caddyfile: caddy $verb failed (tls ${verb_tls#* })"; }
    done
    echo "fleet/Caddyfile: caddy validate passed (tls internal, an ACME e-mail; certificate files adapt)"
else
    echo "fleet/Caddyfile: parsed by check_fleet.py (caddy not installed)"
fi
printf 'check\n' > "$tmp/db_password"
for name in scan2twin.toml worker.toml; do
    # /var/lib/scan2twin (the data folder, the inboxes; -standby the worker's) and the
    # secret's path move into $tmp; the store and the library are SQLite files there.
    sed -e "s#/var/lib/scan2twin#$tmp/data#g" -e "s#/run/secrets/db_password#$tmp/db_password#g" \
        "$here/fleet/$name" > "$tmp/fleet-$name"
    starts "fleet/$name" "$tmp/fleet-$name" SCAN2TWIN_STORE_URL="sqlite://$tmp/twin.sqlite" \
        SCAN2TWIN_LIBRARY_URL="sqlite://$tmp/library.sqlite" SCAN2TWIN_WORKER_ID=check-fleet SCAN2TWIN_SERVER_TOKEN=check
done
echo "deploy/: all checks passed"
