# scan2twin with Docker Compose: the daemon, its data in a named volume, the
# inbox a folder of the host (where a scanner's upload lands).
#   cd deploy
#   token=$(openssl rand -hex 32)
#   printf 'SCAN2TWIN_SERVER_TOKEN=%s\n' "$token" > .env && chmod 600 .env
#   printf 'admin token (shown this once; keep it): %s\n' "$token"; unset token
#   docker compose up -d --build
# Checked by deploy/check.sh (`docker compose config` when Compose is installed,
# always a parse of the keys below).
name: scan2twin

services:
  scan2twin:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    image: scan2twin:latest
    restart: unless-stopped
    # SIGTERM, then the scan in progress finishes before the daemon exits;
    # Docker's default of 10 s would kill it half-way (`docker run --stop-timeout 300`).
    stop_signal: SIGTERM
    stop_grace_period: 5m
    environment:
      # From deploy/.env (mode 0600); the daemon refuses 0.0.0.0 without it.
      SCAN2TWIN_SERVER_TOKEN: ${SCAN2TWIN_SERVER_TOKEN:?set SCAN2TWIN_SERVER_TOKEN in deploy/.env}
    ports:
      - "127.0.0.1:8077:8077"
    volumes:
      - scan2twin-data:/var/lib/scan2twin
      - ./inbox:/var/lib/scan2twin/inbox
    # The same limit as the systemd unit's MemoryMax= (size it to the largest scan).
    mem_limit: 8g
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8077/livez"]
      interval: 30s
      timeout: 5s
      start_period: 60s
      retries: 3

volumes:
  scan2twin-data:
