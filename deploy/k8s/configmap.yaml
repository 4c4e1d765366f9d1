# The daemons' settings: scan2twin.toml for the intake pod, worker.toml for the
# workers — copies of deploy/fleet/scan2twin.toml and deploy/fleet/worker.toml
# (deploy/check_fleet.py fails when they differ: edit both). The Secret's store-url
# overrides [store] url (SCAN2TWIN_STORE_URL); the password is its db-password,
# mounted at /run/secrets/db_password.
apiVersion: v1
kind: ConfigMap
metadata:
  name: scan2twin-config
data:
  scan2twin.toml: |
    # scan2twin for a fleet of plants: the settings of the INTAKE daemon — compose.yaml's
    # scan2twin-1, deploy/k8s/intake.yaml (a copy of this file is in deploy/k8s/configmap.yaml;
    # deploy/check_fleet.py fails when the two differ). The other workers run worker.toml: the same
    # store, the same sites, but no inbox watching, schedules, webhooks or retention, which one
    # daemon of a fleet does alone (docs/store.md, "Several daemons on one PostgreSQL").
    #
    # Every key below is one the daemon reads (unknown keys are errors); see
    # config/scan2twin.example.toml for all of them with their defaults.
    # SCAN2TWIN_<SECTION>_<KEY> environment variables override this file: the
    # deployments set SCAN2TWIN_SERVER_TOKEN and SCAN2TWIN_WORKER_ID that way (and
    # Kubernetes SCAN2TWIN_STORE_URL, from its Secret).

    # The shared folder every worker mounts at this same path (a Docker volume, a
    # ReadWriteMany claim): scans/ (a scan received by one worker is read by the one that
    # claims it), quarantine/, models/ (the library's model files and stored preparations, read
    # by every worker), inbox/<site>/ and models-inbox/ (watched by this daemon).
    # uploads/ is each worker's own (a folder mounted over it): uploads in progress are named
    # after the process id, which is 1 in every container.
    data_dir = "/var/lib/scan2twin"

    # The twin's database, shared by every worker: the queue, layouts, history, events.
    [store]
    url = "postgres://scan2twin@postgres:5432/twin"
    # A Docker secret / a Kubernetes Secret mounted as a file; its first line is the password.
    password_file = "/run/secrets/db_password"

    # One model library for the fleet: the catalogue in the same PostgreSQL (its own schema,
    # scan2twin_library), the model files and stored preparations on the shared folder; every
    # worker rebuilds its warm bank when the library's version moves (docs/library.md).
    [library]
    url = "postgres://scan2twin@postgres:5432/twin"
    password_file = "/run/secrets/db_password"
    files = "/var/lib/scan2twin/models"

    [server]
    # In the container; the TLS reverse proxy (Caddy, an Ingress) is what users reach. A token
    # is required on 0.0.0.0: SCAN2TWIN_SERVER_TOKEN from deploy/fleet/.env or the Secret.
    listen = "0.0.0.0:8077"
    max_upload_mb = 4096
    request_timeout_secs = 30
    upload_idle_secs = 60
    # Below this much free space on the shared folder scans wait in their inbox and
    # /readyz says why (every worker sees the same disk).
    min_free_disk_gb = 20

    [inbox]
    stable_ms = 2000

    # Worker tasks in this daemon; several daemons on one PostgreSQL share the queue.
    # Each daemon's name comes from SCAN2TWIN_WORKER_ID (the container or pod name).
    [worker]
    count = 1
    lease_secs = 60.0
    renew_every_secs = 15.0

    # Scan files are the large part (GB each); layouts and history stay forever.
    [retention]
    keep_days = 90.0

    [delivery]
    timeout_secs = 10
    retry_base_secs = 5
    retry_cap_secs = 3600
    max_attempts = 72

    # The plants. The first is the default site (the unprefixed API routes address it).
    # A scanner drops files into the site's inbox on the shared folder, or uploads them
    # through the proxy: POST /api/v1/sites/<id>/scans?name=FILE.
    [[sites]]
    id = "augsburg-hall-3"
    inbox = "/var/lib/scan2twin/inbox/augsburg-hall-3"
    [sites.schedule]
    # The nightly rescan: the command must put a scan into $SCAN2TWIN_INBOX (it also gets
    # $SCAN2TWIN_SITE). Provide the script on the shared folder, then uncomment:
    # cron = "0 2 * * *"
    # command = "/var/lib/scan2twin/bin/fetch-scan \"$SCAN2TWIN_SITE\" \"$SCAN2TWIN_INBOX\""
    command_timeout_secs = 1800
    overdue_after = "36h"

    [[sites]]
    id = "pilsen-press-shop"
    inbox = "/var/lib/scan2twin/inbox/pilsen-press-shop"
    [sites.schedule]
    # Scanned by an AGV's lidar several times a day.
    overdue_after = "8h"

    [[sites]]
    id = "porto-assembly"
    inbox = "/var/lib/scan2twin/inbox/porto-assembly"
    [sites.schedule]
    # Rescanned by hand once a week.
    overdue_after = "8d"

    # Receivers of change notifications (this daemon sends the whole fleet's outbox).
    # [[webhooks]]
    # url = "https://mes.example.invalid/hooks/scan2twin"
    # secret = "…"
    # events = ["change", "scan_failed", "overdue"]
  worker.toml: |
    # scan2twin for a fleet of plants: the settings of every WORKER besides the intake
    # daemon — compose.yaml's scan2twin-2 (and any you add), deploy/k8s/workers.yaml (a copy
    # of this file is in deploy/k8s/configmap.yaml; deploy/check_fleet.py fails when they differ).
    #
    # A worker takes scans from the shared queue and serves the API and the dashboard, like
    # the intake daemon (scan2twin.toml). What one daemon of a fleet must do alone, it does not
    # do (docs/store.md, "Several daemons on one PostgreSQL"):
    #   - watch the sites' inboxes and the models inbox: two daemons watching one inbox may
    #     both take the same file, so its inboxes are empty folders of its own
    #     (/var/lib/scan2twin-standby: a tmpfs in compose, an emptyDir in Kubernetes);
    #   - run schedules, send webhooks, apply retention: none is configured here.
    # deploy/check_fleet.py checks that this file names the same store, data folder and sites (in
    # the same order) as scan2twin.toml, and none of the above.

    data_dir = "/var/lib/scan2twin"

    [store]
    url = "postgres://scan2twin@postgres:5432/twin"
    password_file = "/run/secrets/db_password"

    [library]
    url = "postgres://scan2twin@postgres:5432/twin"
    password_file = "/run/secrets/db_password"
    files = "/var/lib/scan2twin/models"

    [server]
    listen = "0.0.0.0:8077"
    max_upload_mb = 4096
    request_timeout_secs = 30
    upload_idle_secs = 60
    min_free_disk_gb = 20

    [inbox]
    stable_ms = 2000
    models_dir = "/var/lib/scan2twin-standby/models-inbox"

    [worker]
    count = 1
    lease_secs = 60.0
    renew_every_secs = 15.0

    # The same sites as scan2twin.toml, in the same order (the first is the default site).
    [[sites]]
    id = "augsburg-hall-3"
    inbox = "/var/lib/scan2twin-standby/inbox/augsburg-hall-3"

    [[sites]]
    id = "pilsen-press-shop"
    inbox = "/var/lib/scan2twin-standby/inbox/pilsen-press-shop"

    [[sites]]
    id = "porto-assembly"
    inbox = "/var/lib/scan2twin-standby/inbox/porto-assembly"
