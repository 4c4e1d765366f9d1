# scan2twin for a fleet of plants under Docker Compose: PostgreSQL, two scan2twin
# workers sharing its queue and one folder, and Caddy in front (TLS, both workers
# behind it). One host; see deploy/README.md ("Fleet") for the steps and for
# Kubernetes (deploy/k8s/). In short, in deploy/fleet/:
#   install -d -m 0700 secrets
#   openssl rand -hex 24 > secrets/db_password && chmod 0444 secrets/db_password
#   token=$(openssl rand -hex 32)
#   printf 'SCAN2TWIN_SERVER_TOKEN=%s\nSCAN2TWIN_DOMAIN=twin.plant.example\n' "$token" > .env && chmod 600 .env
#   printf 'admin token (shown this once; keep it): %s\n' "$token"; unset token
#   docker compose up -d --build
# Checked by deploy/check_fleet.py (run by .ci/run and deploy/check.sh): against
# the Compose Specification's JSON schema (schema/, vendored), yamllint, and what
# the fleet needs.
name: scan2twin-fleet

# What every scan2twin worker has in common (each service below adds its name,
# its config and its private folders).
x-scan2twin: &scan2twin
  build:
    context: ../..
    dockerfile: deploy/Dockerfile
  image: scan2twin:latest
  restart: unless-stopped
  depends_on:
    postgres:
      condition: service_healthy
  # SIGTERM, then the scan in progress finishes (Docker's 10 s would cut it).
  stop_signal: SIGTERM
  stop_grace_period: 5m
  read_only: true
  secrets:
    - db_password
  # The same limit as the systemd unit's MemoryMax= (size it to the largest scan).
  mem_limit: 8g
  healthcheck:
    test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8077/livez"]
    interval: 30s
    timeout: 5s
    start_period: 60s
    retries: 3

services:
  postgres:
    image: postgres:15-bookworm
    restart: unless-stopped
    environment:
      POSTGRES_USER: scan2twin
      POSTGRES_DB: twin
      POSTGRES_PASSWORD_FILE: /run/secrets/db_password
    secrets:
      - db_password
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "scan2twin", "-d", "twin"]
      interval: 5s
      timeout: 5s
      start_period: 30s
      retries: 10
    stop_grace_period: 1m

  # The intake worker: processes scans like any worker, and alone watches the
  # sites' inboxes and the models inbox, runs the schedules, sends the webhooks
  # and applies retention (scan2twin.toml).
  scan2twin-1:
    <<: *scan2twin
    environment:
      SCAN2TWIN_WORKER_ID: scan2twin-1
      # From deploy/fleet/.env (mode 0600); the daemon refuses 0.0.0.0 without it.
      SCAN2TWIN_SERVER_TOKEN: ${SCAN2TWIN_SERVER_TOKEN:?set SCAN2TWIN_SERVER_TOKEN in deploy/fleet/.env}
    volumes:
      - ./scan2twin.toml:/etc/scan2twin/scan2twin.toml:ro
      - shared:/var/lib/scan2twin
      # This worker's own uploads in progress (named after the process id: 1 in each container).
      - /var/lib/scan2twin/uploads
    tmpfs:
      - /tmp:size=256m,uid=10001,gid=10001

  # A worker: takes scans from the queue, serves the API and the dashboard
  # (worker.toml: the same store and sites, its inboxes an empty tmpfs).
  # More workers: copy this service as scan2twin-3 with its own
  # SCAN2TWIN_WORKER_ID and add it to the Caddyfile's `to` line.
  scan2twin-2:
    <<: *scan2twin
    environment:
      SCAN2TWIN_WORKER_ID: scan2twin-2
      SCAN2TWIN_SERVER_TOKEN: ${SCAN2TWIN_SERVER_TOKEN:?set SCAN2TWIN_SERVER_TOKEN in deploy/fleet/.env}
    volumes:
      - ./worker.toml:/etc/scan2twin/scan2twin.toml:ro
      - shared:/var/lib/scan2twin
      - /var/lib/scan2twin/uploads
    tmpfs:
      - /tmp:size=256m,uid=10001,gid=10001
      - /var/lib/scan2twin-standby:size=1m,uid=10001,gid=10001

  # TLS in front of both workers: the Caddyfile beside this file.
  caddy:
    image: caddy:2
    restart: unless-stopped
    depends_on:
      - scan2twin-1
      - scan2twin-2
    environment:
      # The name users open (its DNS record points at this host), from .env.
      SCAN2TWIN_DOMAIN: ${SCAN2TWIN_DOMAIN:?set SCAN2TWIN_DOMAIN in deploy/fleet/.env}
      # `internal` (Caddy's own CA; trust its root), an ACME e-mail for a public
      # name, or "/certs/cert.pem /certs/key.pem" (mount them) — the Caddyfile's `tls`.
      SCAN2TWIN_TLS: ${SCAN2TWIN_TLS:-internal}
    ports:
      - "443:443"
      - "443:443/udp"
      - "80:80"
    volumes:
      - ./Caddyfile:/etc/caddy/Caddyfile:ro
      - caddy-data:/data
      - caddy-config:/config

secrets:
  # One line, the database password (see the top of this file); read by
  # PostgreSQL at its first start and by every worker ([store] password_file).
  db_password:
    file: ./secrets/db_password

volumes:
  postgres-data:
  # The shared folder: scans, the model library and its files, the inboxes.
  shared:
  caddy-data:
  caddy-config:
