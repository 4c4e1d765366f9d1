# syntax=docker/dockerfile:1
# scan2twin daemon image. Build from the repository root:
#   docker build -f deploy/Dockerfile -t scan2twin .
# Run (a token is required: the daemon listens on 0.0.0.0 in the container;
# --stop-timeout lets the scan in progress finish, docker stop's 10 s would not):
#   docker run -d -p 8077:8077 --stop-timeout 300 -e SCAN2TWIN_SERVER_TOKEN=… -v scan2twin-data:/var/lib/scan2twin scan2twin
# or deploy/compose.yml (stop_grace_period: 5m). See deploy/README.md.

# 1. Build stage: the release binary (SQLite is compiled in).
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin scan2twin

# 2. Runtime stage: a slim base, a non-root user, the binary and the config.
# fonts-dejavu-core: the PNG floor plans' labels ("DejaVu Sans", found under
# /usr/share/fonts by the renderer; without a font they are drawn without labels).
FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates curl fonts-dejavu-core \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 scan2twin \
 && useradd --system --uid 10001 --gid 10001 --home-dir /var/lib/scan2twin --shell /usr/sbin/nologin scan2twin \
 && mkdir -p /var/lib/scan2twin/uploads \
 && chown -R 10001:10001 /var/lib/scan2twin
# uploads/ exists in the image so that a volume mounted over it (each fleet worker
# keeps its own: deploy/fleet/compose.yaml) starts out owned by uid 10001.
COPY --from=build /src/target/release/scan2twin /usr/local/bin/scan2twin
COPY deploy/scan2twin.toml /etc/scan2twin/scan2twin.toml
ENV SCAN2TWIN_DATA_DIR=/var/lib/scan2twin \
    SCAN2TWIN_SERVER_LISTEN=0.0.0.0:8077
VOLUME ["/var/lib/scan2twin"]
EXPOSE 8077
USER 10001:10001
WORKDIR /var/lib/scan2twin
STOPSIGNAL SIGTERM
# /livez: the process answers (also while the model bank warms up; /readyz,
# for a load balancer, says 503 `warming` until the twin is ready).
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8077/livez || exit 1
ENTRYPOINT ["scan2twin", "--config", "/etc/scan2twin/scan2twin.toml"]
CMD ["serve"]
