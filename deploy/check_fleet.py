#!/usr/bin/env python3
"""Checks the fleet's deployment files (deploy/fleet/, deploy/k8s/); run by .ci/run and deploy/check.sh.

Without Docker, Caddy or a cluster at hand it checks what can be checked from the files:

- yamllint on every YAML file (when the `yamllint` package is installed);
- fleet/compose.yaml against the Compose Specification's JSON schema (fleet/schema/,
  vendored; the `jsonschema` package), then what the fleet needs of it: PostgreSQL with a
  password from a secret file and a pg_isready health check, the workers waiting for it
  healthy, one shared volume, each worker's own uploads folder and worker id, the token
  from .env, the intake worker on scan2twin.toml and the others on worker.toml;
- the probes and the proxy's paths (/livez, /readyz, the event streams) against the GET
  routes the daemon's router serves (crates/service/src/api/mod.rs and its handlers);
- fleet/Caddyfile's routes (parsed here; check.sh adds `caddy validate` when Caddy is
  installed): upstreams = the compose file's workers on their port, a health check on
  /livez, the event streams unbuffered, TLS;
- fleet/scan2twin.toml and fleet/worker.toml: every key is one of
  config/scan2twin.example.toml (which the service crate's tests hold to the settings
  types; read with scripts/config-doc's parser) with a value of its type, and every
  SCAN2TWIN_… variable the deployments set names a key; then one store, data folder and
  list of sites in both, and only the intake daemon watching inboxes or running
  schedules, webhooks, retention (check.sh also starts the daemon on each, when built);
- k8s/: kustomization.yaml uses only fields of kustomize's and lists exactly the
  manifests; each manifest passes the Kubernetes schemas (`kubernetes-validate`, bundled
  schemas, offline, strict: unknown fields are errors); then the probes, the worker id from the pod's name, every Secret,
  ConfigMap and claim a pod names exists with that key (the Secret's keys: those of
  secret.example.yaml, which is validated but never applied), non-root and read-only root
  file system, the example Secret holds placeholders only, the ConfigMap's files equal fleet/'s.

Every check prints one line saying what it checked; a failure names the file and what
is wrong, and the exit status is 1. Nothing is fetched from the network: the schemas are
the vendored Compose one and those kubernetes-validate ships. --require: a missing Python
package is a failure (.ci/run passes it, having installed deploy/requirements-check.txt
into target/deploy-pyenv), else it is said and skipped.

    target/deploy-pyenv/bin/python3 deploy/check_fleet.py --require
"""

import importlib.machinery
import importlib.util
import json
import re
import sys
import tomllib
from pathlib import Path

try:
    import yaml
except ImportError:  # check.sh only runs this when yaml imports
    sys.exit("check_fleet.py: needs PyYAML (pip install -r deploy/requirements-check.txt)")

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
FLEET = HERE / "fleet"
K8S = HERE / "k8s"
DATA_DIR = "/var/lib/scan2twin"
STANDBY = "/var/lib/scan2twin-standby"
UPLOADS = DATA_DIR + "/uploads"
EVENT_PATHS = {"/api/v1/events", "/api/v1/sites/*/events"}

failures = []
require = "--require" in sys.argv[1:]


def fail(where, what):
    failures.append(f"{where}: {what}")


_reported = 0  # failures already accounted for by a report() line


def report(line):
    """Ends a group of checks: `ok   line`, or `FAIL line` when a check since the last
    report failed (the failures themselves are listed at the end, on stderr)."""
    global _reported
    new = len(failures) - _reported
    _reported = len(failures)
    print(f"ok   {line}" if not new else f"FAIL {line} — {new} problem{'s' if new > 1 else ''}, listed below")


def check(cond, where, what):
    if not cond:
        fail(where, what)
    return cond


def missing(package, what):
    if require:
        fail(package, f"not installed, so {what} is not checked (pip install -r deploy/requirements-check.txt)")
    else:
        print(f"{what}: skipped ({package} not installed)")


def load_yaml(path):
    try:
        return list(yaml.safe_load_all(path.read_text()))
    except yaml.YAMLError as e:
        fail(path.name, f"not YAML: {e}")
        return []


# --- yamllint ------------------------------------------------------------------------------
YAMLLINT = """
extends: default
rules:
  line-length: {max: 120}
  document-start: disable
  truthy: {check-keys: false}
"""


def lint(files):
    try:
        from yamllint import config, linter
    except ImportError:
        return missing("yamllint", "yamllint of fleet/compose.yaml and k8s/*.yaml")
    conf = config.YamlLintConfig(YAMLLINT)
    for f in files:
        for p in linter.run(f.read_text(), conf, str(f)):
            fail(f.relative_to(HERE), f"yamllint line {p.line}: {p.desc} ({p.rule})")
    report(f"yamllint: {len(files)} files")


# --- the daemon's HTTP routes -------------------------------------------------------------
API = ROOT / "crates" / "service" / "src" / "api"


def served_routes():
    """The GET paths the daemon serves, read from its router (api/mod.rs): `fn probes()`'s
    routes at the root, `fn routes()`'s under /api/v1 (each also under /api/v1/sites/*),
    each path from the handler's `#[utoipa::path(get, path = …)]`."""
    text = (API / "mod.rs").read_text()
    served = set()
    for fn, prefixes in [("probes", [""]), ("routes", ["/api/v1", "/api/v1/sites/*"])]:
        body = re.search(rf"\nfn {fn}\(.*?\n}}\n", text, re.S)
        if not body:
            fail("crates/service/src/api/mod.rs", f"no fn {fn}(): the route check needs updating")
            continue
        for module, handler in re.findall(r"(\w+)::(\w+)", " ".join(re.findall(r"routes!\(([^)]*)\)", body.group(0)))):
            source = API / f"{module}.rs"
            if not source.is_file():
                continue
            m = re.search(rf'#\[utoipa::path\(\s*get,\s*path\s*=\s*"([^"]+)"(?:(?!#\[utoipa::path).)*?'
                          rf"pub async fn {handler}\b", source.read_text(), re.S)
            if m:
                served.update(prefix + m.group(1) for prefix in prefixes)
    return served


def check_route(served, where, what, path):
    check(path in served, where, f"{what} {path} is not a GET route the daemon serves (crates/service/src/api/mod.rs)")


# --- the compose file ----------------------------------------------------------------------
def workers_of(compose):
    """The scan2twin services (built from deploy/Dockerfile), intake first as listed."""
    return {n: s for n, s in compose.get("services", {}).items() if "deploy/Dockerfile" in str(s.get("build"))}


def env_of(service):
    env = service.get("environment", {})
    if isinstance(env, list):
        env = dict(e.split("=", 1) for e in env)
    return env


def check_compose(path, tomls, known, served):
    docs = load_yaml(path)
    if not docs:
        return {}
    compose = docs[0]
    try:
        import jsonschema
    except ImportError:
        missing("jsonschema", "compose.yaml against the Compose schema")
    else:
        schema = json.loads((FLEET / "schema" / "compose-spec.json").read_text())
        errors = sorted(jsonschema.Draft7Validator(schema).iter_errors(compose), key=lambda e: list(e.path))
        for e in errors:
            fail(path.name, f"schema: at {'/'.join(map(str, e.path)) or 'top'}: {e.message}")
        report("compose.yaml: against the Compose Specification schema (fleet/schema/)")
    where = path.name
    services = compose.get("services", {})
    pg = services.get("postgres", {})
    check(str(pg.get("image", "")).startswith("postgres:"), where, "no postgres service on the official image")
    pg_test = " ".join(map(str, pg.get("healthcheck", {}).get("test", [])))
    check("pg_isready" in pg_test, where, "postgres: the healthcheck does not run pg_isready")
    secret_file = env_of(pg).get("POSTGRES_PASSWORD_FILE", "")
    secret = secret_file.removeprefix("/run/secrets/")
    check(secret_file.startswith("/run/secrets/") and secret in pg.get("secrets", []), where,
          "postgres: POSTGRES_PASSWORD_FILE is not one of its /run/secrets/ files")
    source = compose.get("secrets", {}).get(secret, {}).get("file")
    check(source is not None, where, f"secret {secret!r} has no file")
    check(any(str(v).startswith("postgres-data:/var/lib/postgresql/data") for v in pg.get("volumes", [])),
          where, "postgres: its data is not in a named volume")

    workers = workers_of(compose)
    check(len(workers) >= 2, where, f"{len(workers)} scan2twin workers, not at least two")
    ids = set()
    for name, s in workers.items():
        w = f"{where}: {name}"
        dep = s.get("depends_on", {})
        check(isinstance(dep, dict) and dep.get("postgres", {}).get("condition") == "service_healthy", w,
              "does not wait for postgres to be healthy (depends_on condition service_healthy)")
        env = env_of(s)
        check_env_names(known, w, env)
        wid = env.get("SCAN2TWIN_WORKER_ID")
        check(wid and wid not in ids, w, f"SCAN2TWIN_WORKER_ID {wid!r} is missing or another worker's")
        ids.add(wid)
        check(str(env.get("SCAN2TWIN_SERVER_TOKEN", "")).startswith("${SCAN2TWIN_SERVER_TOKEN:?"), w,
              "the token is not ${SCAN2TWIN_SERVER_TOKEN:?…} from .env")
        check(secret in s.get("secrets", []), w, f"does not get the secret {secret!r}")
        vols = [str(v) for v in s.get("volumes", [])]
        check(f"shared:{DATA_DIR}" in vols, w, f"does not mount the shared volume at {DATA_DIR}")
        check(UPLOADS in vols, w, f"has no folder of its own at {UPLOADS} (uploads are named after pid 1)")
        config = [v.split(":")[0] for v in vols if ":/etc/scan2twin/scan2twin.toml" in v]
        check(len(config) == 1, w, "does not mount its config at /etc/scan2twin/scan2twin.toml")
        is_intake = name == next(iter(workers))
        want = "./scan2twin.toml" if is_intake else "./worker.toml"
        check(config == [want], w, f"runs {config}, not {want}")
        if not is_intake:
            check(any(str(t).startswith(STANDBY + ":") for t in s.get("tmpfs", [])), w,
                  f"worker.toml's inboxes under {STANDBY} are not a tmpfs of its own")
        grace = str(s.get("stop_grace_period", "10s"))
        check(grace not in ("", "10s"), w, "stop_grace_period must cover a scan")
        check(s.get("read_only") is True, w, "the root file system is not read-only")
        test = " ".join(map(str, s.get("healthcheck", {}).get("test", [])))
        url = re.search(r"http://127\.0\.0\.1:8077(/\S*)", test)
        if check(url, w, "the healthcheck does not GET http://127.0.0.1:8077/…"):
            check_route(served, w, "the healthcheck's", url.group(1))
        check("command" not in s and "entrypoint" not in s, w,
              "sets command/entrypoint: the image's `scan2twin --config … serve` is the fleet's")
        port = tomls.get(want.removeprefix("./"), {}).get("server", {}).get("listen", "").rsplit(":", 1)[-1]
        check(port == "8077", w, f"{want} does not listen on 8077")
    check("shared" in compose.get("volumes", {}), where, "no shared volume declared")
    caddy = services.get("caddy", {})
    check("./Caddyfile:/etc/caddy/Caddyfile:ro" in caddy.get("volumes", []), where, "caddy does not mount ./Caddyfile")
    check(any(str(p).startswith("443:443") for p in caddy.get("ports", [])), where, "caddy does not publish 443")
    for rel in ["./scan2twin.toml", "./worker.toml", "./Caddyfile"]:
        check((FLEET / rel).is_file(), where, f"{rel} does not exist")
    report(f"compose.yaml: postgres (secret file, pg_isready), {len(workers)} workers "
          f"({', '.join(workers)}: own ids, shared volume, own uploads, token from .env), caddy")
    return compose


# --- the Caddyfile -------------------------------------------------------------------------
def caddy_blocks(text):
    """The Caddyfile as nested blocks: a list of (tokens of a line, child block or None)."""
    tokens = []  # (line number, token)
    for n, line in enumerate(text.splitlines(), 1):
        for m in re.finditer(r'"(?:[^"\\]|\\.)*"|#.*|\S+', line):
            t = m.group(0)
            if t.startswith("#") and (m.start() == 0 or line[m.start() - 1].isspace()):
                break
            tokens.append((n, t.strip('"')))
    root, stack, line, last = [], [], [], None
    current = root
    for n, t in tokens:
        if last is not None and n != last and line:
            current.append((line, None))
            line = []
        last = n
        if t == "{":
            child = []
            current.append((line, child))
            stack.append(current)
            current, line = child, []
        elif t == "}":
            if line:
                current.append((line, None))
                line = []
            if not stack:
                raise ValueError(f"line {n}: a }} closes nothing")
            current = stack.pop()
            last = None
        else:
            line.append(t)
    if line:
        current.append((line, None))
    if stack:
        raise ValueError("a { is never closed")
    return root


def walk(block):
    for line, child in block:
        yield line, child
        if child:
            yield from walk(child)


def check_caddyfile(path, compose, served):
    where = path.name
    try:
        blocks = caddy_blocks(path.read_text())
    except ValueError as e:
        return fail(where, f"does not parse: {e}")
    snippets = {line[0][1:-1]: child for line, child in blocks if line and line[0].startswith("(")}
    sites = [(line, child) for line, child in blocks if line and not line[0].startswith("(") and child is not None]
    check(len(sites) == 1, where, f"{len(sites)} site blocks, not one")
    if not sites:
        return
    site = sites[0][1]

    def resolve(block):
        out = []
        for line, child in block:
            if line[:1] == ["import"] and len(line) == 2:
                if check(line[1] in snippets, where, f"imports {line[1]!r}, which is not defined"):
                    out.extend(resolve(snippets[line[1]]))
            else:
                out.append((line, resolve(child) if child else child))
        return out

    site = resolve(site)
    check(any(line[:1] == ["tls"] and len(line) >= 2 for line, _ in site), where, "the site has no tls line")
    matchers = {line[0]: line[2:] for line, _ in site if line and line[0].startswith("@") and line[1:2] == ["path"]}
    proxies = []  # (matcher or None, the reverse_proxy block)
    for line, child in site:
        if line[:1] == ["handle"] and child:
            for inner, block in child:
                if inner[:1] == ["reverse_proxy"]:
                    proxies.append((line[1] if len(line) > 1 else None, block or []))
        elif line[:1] == ["reverse_proxy"]:
            proxies.append((line[1] if len(line) > 1 and line[1].startswith("@") else None, child or []))
    check(len(proxies) >= 1, where, "no reverse_proxy")
    workers = set(workers_of(compose))
    want = {f"{w}:8077" for w in workers}
    streams = False  # a reverse_proxy serves the event streams
    for matcher, block in proxies:
        opts = {line[0]: line[1:] for line, _ in block if line}
        ups = set(opts.get("to", []))
        check(ups == want, where, f"reverse_proxy{' ' + matcher if matcher else ''} goes to {sorted(ups)}, not the workers {sorted(want)}")
        check(opts.get("health_uri") == ["/livez"], where, f"reverse_proxy {matcher or ''}: no active health check on /livez")
        for uri in opts.get("health_uri", []):
            check_route(served, where, "health_uri", uri)
        if matcher and EVENT_PATHS <= set(matchers.get(matcher, [])):
            streams = True
            check(opts.get("flush_interval") == ["-1"], where,
                  f"{matcher}: the event streams are buffered (flush_interval -1 missing)")
    check(streams, where, f"no reverse_proxy of its own for the event streams {sorted(EVENT_PATHS)}")
    for events in sorted(EVENT_PATHS):
        check_route(served, where, "the event stream", events)
    report(f"Caddyfile: one TLS site, {len(proxies)} reverse_proxy to {', '.join(sorted(want))} "
          "with a health check on /livez, the event streams unbuffered")


# --- the settings the daemon knows ---------------------------------------------------------
def load_config_doc():
    """scripts/config-doc as a module: its parser of config/scan2twin.example.toml."""
    path = ROOT / "scripts" / "config-doc"
    loader = importlib.machinery.SourceFileLoader("config_doc", str(path))
    module = importlib.util.module_from_spec(importlib.util.spec_from_loader("config_doc", loader))
    loader.exec_module(module)
    return module


class Known:
    """Every key of the settings, by section ("" the top level, "server.tokens" a list of
    tables), with the example's value text; the SCAN2TWIN_… variable of each."""

    def __init__(self):
        doc = load_config_doc()
        sections = doc.parse((ROOT / "config" / "scan2twin.example.toml").read_text())
        self.keys = {name: {k: v for k, v, _, _ in keys} for name, _, keys in sections}
        self.lists = set(doc.LISTS)
        self.env = {doc.env_name(name, k): f"[{name}] {k}" if name else k
                    for name, _, keys in sections if name not in self.lists for k, _, _, _ in keys}


def toml_kind(value):
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, (int, float)):
        return "number" if isinstance(value, float) else "integer"
    return {str: "string", list: "array", dict: "table"}.get(type(value), type(value).__name__)


def check_table(known, where, section, table):
    """Every key of `table` (the settings' `section`) is a real one with a value of its type."""
    keys = known.keys.get(section)
    if keys is None:
        return fail(where, f"[{section}] is no section of the settings")
    for key, value in table.items():
        path = f"{section}.{key}" if section else key
        if isinstance(value, dict) and path in known.keys:
            check_table(known, where, path, value)
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value) and path in known.lists:
            for item in value:
                check_table(known, where, path, item)
        elif key not in keys:
            fail(where, f"{'[' + section + '] ' if section else ''}{key}: no such key "
                        f"(config/scan2twin.example.toml, docs/configuration.md)")
        elif isinstance(value, dict) and key in known.keys:
            check_table(known, where, key, value)  # [[sites]] schedule: the keys of [schedule]
        else:
            try:
                example = tomllib.loads(f"x = {keys[key]}")["x"]
            except tomllib.TOMLDecodeError:
                continue  # `…`: any value
            want, have = toml_kind(example), toml_kind(value)
            if want != have and {want, have} != {"number", "integer"}:
                fail(where, f"{'[' + section + '] ' if section else ''}{key} = {value!r}: "
                            f"{'an' if have[0] in 'aeiou' else 'a'} {have}, the settings take "
                            f"{'an' if want[0] in 'aeiou' else 'a'} {want} (e.g. {keys[key]})")


def check_env_names(known, where, names):
    """Each SCAN2TWIN_… variable a deployment sets names a setting (the daemon refuses one
    that names a section but no key of it, and ignores the others)."""
    for name in names:
        if name.startswith("SCAN2TWIN_"):
            check(name in known.env, where, f"{name} names no setting (docs/configuration.md)")


def check_keys(known, tomls):
    for name, table in tomls.items():
        check_table(known, name, "", table)
    report(f"{', '.join(tomls)}: every key a setting of config/scan2twin.example.toml, of its type")


# --- the two daemons' configs --------------------------------------------------------------
def check_tomls():
    tomls = {}
    for name in ["scan2twin.toml", "worker.toml"]:
        try:
            tomls[name] = tomllib.loads((FLEET / name).read_text())
        except (OSError, tomllib.TOMLDecodeError) as e:
            fail(name, f"not TOML: {e}")
    if len(tomls) < 2:
        return tomls
    intake, worker = tomls["scan2twin.toml"], tomls["worker.toml"]
    w = "worker.toml"
    for key in ["data_dir", "store"]:
        check(intake.get(key) == worker.get(key), w, f"{key} differs from scan2twin.toml's")
    check(intake.get("server", {}).get("listen") == worker.get("server", {}).get("listen"), w,
          "[server] listen differs from scan2twin.toml's")
    check(intake.get("data_dir") == DATA_DIR, "scan2twin.toml", f"data_dir is not {DATA_DIR} (where the volume is)")
    ids = [s.get("id") for s in intake.get("sites", [])]
    check(len(ids) >= 3, "scan2twin.toml", f"{len(ids)} example sites, not three")
    check([s.get("id") for s in worker.get("sites", [])] == ids, w,
          f"its [[sites]] are not scan2twin.toml's, in the same order ({ids})")
    for s in intake.get("sites", []):
        check(str(s.get("inbox", "")).startswith(DATA_DIR + "/"), "scan2twin.toml",
              f"site {s.get('id')}: the inbox is not on the shared folder")
    for s in worker.get("sites", []):
        check(str(s.get("inbox", "")).startswith(STANDBY + "/"), w,
              f"site {s.get('id')}: the inbox is not an empty folder of its own under {STANDBY}")
        check("schedule" not in s, w, f"site {s.get('id')}: has a schedule (the intake daemon's alone)")
    check(str(worker.get("inbox", {}).get("models_dir", "")).startswith(STANDBY + "/"), w,
          f"[inbox] models_dir is not under {STANDBY}: it would import the shared models inbox twice")
    for section in ["schedule", "webhooks", "retention"]:
        check(section not in worker, w, f"[{section}] is the intake daemon's alone")
    report(f"scan2twin.toml, worker.toml: one store and data folder, sites {', '.join(ids)} in both; "
          "only the intake watches inboxes, schedules, webhooks, retention")
    return tomls


# --- Kubernetes ----------------------------------------------------------------------------
# The fields of a Kustomization (kustomize.config.k8s.io/v1beta1) this folder may use.
KUSTOMIZE_FIELDS = {"apiVersion", "kind", "metadata", "resources", "labels", "images", "namespace",
                    "namePrefix", "nameSuffix", "configMapGenerator", "secretGenerator",
                    "generatorOptions", "patches", "replicas", "components"}


def check_k8s(tomls, known, served):
    kust = (load_yaml(K8S / "kustomization.yaml") or [{}])[0]
    check(kust.get("apiVersion") == "kustomize.config.k8s.io/v1beta1" and kust.get("kind") == "Kustomization",
          "kustomization.yaml", "is not a kustomize.config.k8s.io/v1beta1 Kustomization")
    for field in sorted(set(kust) - KUSTOMIZE_FIELDS):
        fail("kustomization.yaml", f"{field}: not a Kustomization field this check knows")
    listed = kust.get("resources", [])
    # secret.example.yaml is the Secret made by hand: never applied, so never listed.
    present = sorted(p.name for p in K8S.glob("*.yaml") if p.name != "kustomization.yaml")
    applied = [p for p in present if not p.endswith(".example.yaml")]
    check(sorted(listed) == applied, "kustomization.yaml", f"lists {sorted(listed)}, the folder holds {applied}")
    objects = {}
    try:
        import kubernetes_validate
    except ImportError:
        kubernetes_validate = None
        missing("kubernetes-validate", "k8s/*.yaml against the Kubernetes schemas")
    version = kubernetes_validate.latest_version() if kubernetes_validate else None
    for name in present:
        for obj in load_yaml(K8S / name):
            if not isinstance(obj, dict):
                fail(name, "a document that is not a mapping")
                continue
            objects[(obj.get("kind"), obj.get("metadata", {}).get("name"))] = obj
            check("namespace" not in obj.get("metadata", {}), name, "names a namespace (the manifests are namespace-free)")
            if kubernetes_validate:
                try:
                    kubernetes_validate.validate(obj, version, strict=True)
                except kubernetes_validate.ValidationError as e:
                    fail(name, f"Kubernetes {version} schema: at {'/'.join(map(str, e.path)) or 'top'}: {e.message}")
                except Exception as e:  # unknown kind, bad schema
                    fail(name, f"cannot validate: {e}")
    if kubernetes_validate:
        report(f"k8s: {len(objects)} objects against the Kubernetes {version} schemas (strict, offline)")

    secret = objects.get(("Secret", "scan2twin"), {})
    values = {**secret.get("stringData", {}), **secret.get("data", {})}
    for key, value in values.items():
        check("CHANGE-ME" in str(value) or "example.invalid" in str(value), "secret.example.yaml",
              f"{key} is not a placeholder (CHANGE-ME…, example.invalid): never commit a real secret")
    config = objects.get(("ConfigMap", "scan2twin-config"), {}).get("data", {})
    for name in ["scan2twin.toml", "worker.toml"]:
        check(config.get(name) == (FLEET / name).read_text(), "configmap.yaml",
              f"{name} is not a copy of deploy/fleet/{name}")
    claims = {n: o for (k, n), o in objects.items() if k == "PersistentVolumeClaim"}
    for n, o in claims.items():
        check(o["spec"].get("accessModes") == ["ReadWriteMany"], "pvc.yaml", f"{n} is not ReadWriteMany")

    deployments = {n: o for (k, n), o in objects.items() if k == "Deployment"}
    check(set(deployments) == {"scan2twin-intake", "scan2twin-worker"}, "k8s", f"Deployments {sorted(deployments)}")
    images = {i["name"] for i in kust.get("images", [])}
    port = tomls.get("worker.toml", {}).get("server", {}).get("listen", ":").rsplit(":", 1)[-1]
    labels = []
    for n, d in deployments.items():
        check_pod(n, d, objects, values, config, claims, images, port, known, served)
        labels.append(d["spec"]["template"]["metadata"].get("labels", {}))
    spec = deployments.get("scan2twin-worker", {}).get("spec", {})
    check(spec.get("replicas") == 2, "workers.yaml", "not 2 replicas")
    intake = deployments.get("scan2twin-intake", {}).get("spec", {})
    check(intake.get("replicas") == 1 and intake.get("strategy", {}).get("type") == "Recreate", "intake.yaml",
          "the intake must be 1 replica with strategy Recreate (never two watching the inboxes)")
    service = objects.get(("Service", "scan2twin"), {}).get("spec", {})
    selector = service.get("selector", {})
    for lab in labels:
        check(selector and all(lab.get(k) == v for k, v in selector.items()), "service.yaml",
              f"the selector {selector} misses pods labelled {lab}")
    check([p.get("targetPort") for p in service.get("ports", [])] == ["http"], "service.yaml", "targetPort is not http")
    report("k8s: probes /readyz and /livez, worker id from the pod name, secrets/config/claim keys exist, "
          "non-root read-only pods, placeholder Secret, the ConfigMap equals deploy/fleet/")


def check_pod(name, d, objects, secret_values, config, claims, images, port, known, served):
    where = f"{name}"
    pod = d["spec"]["template"]["spec"]
    check(d["spec"]["selector"]["matchLabels"].items() <= d["spec"]["template"]["metadata"]["labels"].items(),
          where, "the selector does not match the pod's labels")
    sc = pod.get("securityContext", {})
    check(sc.get("runAsNonRoot") is True and sc.get("runAsUser") == 10001, where, "pods do not run as uid 10001, non-root")
    check(pod.get("terminationGracePeriodSeconds", 30) >= 300, where, "terminationGracePeriodSeconds must cover a scan")
    volumes = {v["name"]: v for v in pod.get("volumes", [])}
    containers = pod.get("containers", [])
    check(len(containers) == 1, where, "not one container")
    for c in containers:
        check(c.get("image") in images, where, f"image {c.get('image')!r} is not kustomization.yaml's")
        csc = c.get("securityContext", {})
        check(csc.get("readOnlyRootFilesystem") is True and csc.get("allowPrivilegeEscalation") is False, where,
              "the container's root file system is not read-only or it may escalate")
        ports = {p.get("name"): p.get("containerPort") for p in c.get("ports", [])}
        check(ports.get("http") == int(port or 0), where, f"containerPort http is not the config's {port}")
        for probe, path in [("readinessProbe", "/readyz"), ("livenessProbe", "/livez"), ("startupProbe", "/livez")]:
            get = c.get(probe, {}).get("httpGet", {})
            check(get.get("path") == path and get.get("port") in ports, where, f"{probe} is not GET {path} on a port")
            if get.get("path"):
                check_route(served, where, probe, get["path"])
        res = c.get("resources", {})
        check(res.get("requests", {}).get("memory") and res.get("limits", {}).get("memory"), where,
              "no memory request and limit")
        env = {e["name"]: e for e in c.get("env", [])}
        check_env_names(known, where, env)
        # The image's entrypoint is `scan2twin --config /etc/scan2twin/scan2twin.toml`.
        check("command" not in c and c.get("args") == ["serve"], where,
              f"args {c.get('args')} (command {c.get('command')}): the fleet runs the image's entrypoint with [serve]")
        field = env.get("SCAN2TWIN_WORKER_ID", {}).get("valueFrom", {}).get("fieldRef", {}).get("fieldPath")
        check(field == "metadata.name", where, "SCAN2TWIN_WORKER_ID is not the pod's name (downward API)")
        for e in env.values():
            ref = e.get("valueFrom", {}).get("secretKeyRef")
            if ref:
                check(ref.get("name") == "scan2twin" and ref.get("key") in secret_values, where,
                      f"{e['name']}: secret key {ref.get('key')!r} is not in secret.example.yaml")
        mounts = {m["mountPath"]: m for m in c.get("volumeMounts", [])}
        for m in mounts.values():
            check(m["name"] in volumes, where, f"mounts {m['name']!r}, which is no volume")
        shared = volumes.get(mounts.get(DATA_DIR, {}).get("name"), {})
        claim = shared.get("persistentVolumeClaim", {}).get("claimName")
        check(claim in claims, where, f"{DATA_DIR} is not the shared claim")
        check("emptyDir" in volumes.get(mounts.get(UPLOADS, {}).get("name"), {}), where,
              f"{UPLOADS} is not an emptyDir of the pod (uploads are named after pid 1)")
        cfg = volumes.get(mounts.get("/etc/scan2twin", {}).get("name"), {}).get("configMap", {})
        keys = [i["key"] for i in cfg.get("items", []) if i.get("path") == "scan2twin.toml"]
        want = "worker.toml" if name == "scan2twin-worker" else "scan2twin.toml"
        check(keys == [want] and want in config, where, f"/etc/scan2twin/scan2twin.toml is {keys}, not {want}")
        if want == "worker.toml":
            check("emptyDir" in volumes.get(mounts.get(STANDBY, {}).get("name"), {}), where,
                  f"{STANDBY} (worker.toml's inboxes) is not an emptyDir of the pod")
        sec = volumes.get(mounts.get("/run/secrets", {}).get("name"), {}).get("secret", {})
        items = {i["path"]: i["key"] for i in sec.get("items", [])}
        check(items.get("db_password") in secret_values, where,
              "/run/secrets/db_password ([store] password_file) is not the Secret's db-password")


def main():
    known = Known()
    tomls = check_tomls()
    check_keys(known, tomls)
    served = served_routes()
    for probe in ["/livez", "/readyz"]:
        check_route(served, "crates/service/src/api/mod.rs", "the probe", probe)
    report(f"routes: /livez, /readyz at the root, {', '.join(sorted(EVENT_PATHS))} among the "
          f"{len(served)} GET paths of crates/service/src/api/mod.rs")
    compose = check_compose(FLEET / "compose.yaml", tomls, known, served)
    check_caddyfile(FLEET / "Caddyfile", compose, served)
    check_k8s(tomls, known, served)
    lint([FLEET / "compose.yaml", *sorted(K8S.glob("*.yaml"))])
    for f in failures:
        print(f"check_fleet.py: {f}", file=sys.stderr)
    if failures:
        print(f"check_fleet.py: {len(failures)} problems", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
