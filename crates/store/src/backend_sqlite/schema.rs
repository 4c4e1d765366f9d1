//! The SQLite schema and its migrations, applied in order at open; the
//! version is SQLite's `user_version`. These steps are what every twin.sqlite
//! written since the first release holds: they are never edited, only added to
//! (PostgreSQL has its own list, `backend_pg::schema`). `scan2twin_sql::sqlite`
//! runs them.

/// Each step brings the schema from version `index` to `index + 1`.
pub(super) const MIGRATIONS: &[&str] = &[
    r#"
CREATE TABLE scans (
    seq         INTEGER PRIMARY KEY AUTOINCREMENT,
    id          TEXT NOT NULL UNIQUE,
    file_name   TEXT NOT NULL,
    source      TEXT NOT NULL,
    path        TEXT NOT NULL,
    bytes       INTEGER NOT NULL,
    sha256      TEXT,
    points      INTEGER,
    status      TEXT NOT NULL,
    attempts    INTEGER NOT NULL DEFAULT 0,
    error       TEXT,
    received_at TEXT NOT NULL,
    started_at  TEXT,
    finished_at TEXT,
    timings     TEXT,
    version     INTEGER
);
CREATE INDEX scans_status ON scans(status, seq);

CREATE TABLE layout_versions (
    version    INTEGER PRIMARY KEY,
    scan_id    TEXT REFERENCES scans(id),
    kind       TEXT NOT NULL,
    created_at TEXT NOT NULL,
    note       TEXT,
    layout     TEXT NOT NULL
);
CREATE INDEX layout_versions_time ON layout_versions(created_at);

CREATE TABLE placements (
    version   INTEGER NOT NULL REFERENCES layout_versions(version),
    facility  TEXT NOT NULL,
    model     TEXT NOT NULL,
    status    TEXT NOT NULL,
    placement TEXT NOT NULL,
    PRIMARY KEY (version, facility)
);
CREATE INDEX placements_facility ON placements(facility, version);

CREATE TABLE facilities (
    id              TEXT PRIMARY KEY,
    model           TEXT NOT NULL,
    status          TEXT NOT NULL,
    first_version   INTEGER NOT NULL,
    last_version    INTEGER NOT NULL,
    removed_version INTEGER
);

CREATE TABLE changes (
    seq      INTEGER PRIMARY KEY AUTOINCREMENT,
    version  INTEGER NOT NULL REFERENCES layout_versions(version),
    scan_id  TEXT,
    time     TEXT NOT NULL,
    kind     TEXT NOT NULL,
    facility TEXT NOT NULL,
    change   TEXT NOT NULL
);
CREATE INDEX changes_time ON changes(time);

CREATE TABLE events (
    seq     INTEGER PRIMARY KEY AUTOINCREMENT,
    id      TEXT NOT NULL UNIQUE,
    type    TEXT NOT NULL,
    time    TEXT NOT NULL,
    scan_id TEXT,
    body    TEXT NOT NULL
);

CREATE TABLE deliveries (
    event_seq       INTEGER NOT NULL REFERENCES events(seq),
    webhook         TEXT NOT NULL,
    state           TEXT NOT NULL,
    attempts        INTEGER NOT NULL DEFAULT 0,
    next_attempt_at TEXT NOT NULL,
    last_error      TEXT,
    delivered_at    TEXT,
    PRIMARY KEY (event_seq, webhook)
);
CREATE INDEX deliveries_due ON deliveries(state, next_attempt_at);
"#,
    // 2: who changed what (issue 31): the token's name on versions and changes,
    // and the audit trail of every person's call that changed the twin or the library.
    r#"
ALTER TABLE layout_versions ADD COLUMN actor TEXT;
ALTER TABLE changes ADD COLUMN actor TEXT;
CREATE TABLE audit (
    seq     INTEGER PRIMARY KEY AUTOINCREMENT,
    time    TEXT NOT NULL,
    actor   TEXT,
    action  TEXT NOT NULL,
    target  TEXT NOT NULL,
    version INTEGER,
    detail  TEXT NOT NULL
);
CREATE INDEX audit_time ON audit(time);
"#,
    // 3: planned layouts (issue 34): a planner's layout as read from its file
    // (JSON, `plans.rs`), with its name, source file, who uploaded it and when.
    r#"
CREATE TABLE plans (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    name        TEXT NOT NULL,
    format      TEXT NOT NULL,
    unit        TEXT NOT NULL,
    file_name   TEXT NOT NULL,
    bytes       INTEGER NOT NULL,
    sha256      TEXT NOT NULL,
    facilities  INTEGER NOT NULL,
    uploaded_at TEXT NOT NULL,
    actor       TEXT,
    plan        TEXT NOT NULL
);
"#,
    // 4: sites (issue 32): every scan, version, change, event, audit row and
    // plan belongs to a site; what was stored before belongs to `default`.
    // Facility ids are per site: the table is made again keyed (site, id).
    r#"
ALTER TABLE scans ADD COLUMN site TEXT NOT NULL DEFAULT 'default';
CREATE INDEX scans_site ON scans(site, status, seq);
ALTER TABLE layout_versions ADD COLUMN site TEXT NOT NULL DEFAULT 'default';
CREATE INDEX layout_versions_site ON layout_versions(site, version);
ALTER TABLE changes ADD COLUMN site TEXT NOT NULL DEFAULT 'default';
CREATE INDEX changes_site_time ON changes(site, time);
ALTER TABLE events ADD COLUMN site TEXT NOT NULL DEFAULT 'default';
CREATE INDEX events_site ON events(site, seq);
ALTER TABLE audit ADD COLUMN site TEXT NOT NULL DEFAULT 'default';
ALTER TABLE plans ADD COLUMN site TEXT NOT NULL DEFAULT 'default';
CREATE TABLE facilities_by_site (
    site            TEXT NOT NULL DEFAULT 'default',
    id              TEXT NOT NULL,
    model           TEXT NOT NULL,
    status          TEXT NOT NULL,
    first_version   INTEGER NOT NULL,
    last_version    INTEGER NOT NULL,
    removed_version INTEGER,
    PRIMARY KEY (site, id)
);
INSERT INTO facilities_by_site (site, id, model, status, first_version, last_version, removed_version)
    SELECT 'default', id, model, status, first_version, last_version, removed_version FROM facilities;
DROP TABLE facilities;
ALTER TABLE facilities_by_site RENAME TO facilities;
"#,
    // 5: leases (issue 32 item 4): the worker holding (or that last held) a
    // scan, and when its lease expires unless renewed (`lease.rs`).
    r#"
ALTER TABLE scans ADD COLUMN worker TEXT;
ALTER TABLE scans ADD COLUMN lease_until TEXT;
"#,
    // 6: leases beyond the queue (issue 32 item 4): one lease per webhook
    // receiver, so one worker at a time drains it, in order (`deliveries.rs`),
    // each delivery naming the worker that last took it; and one per job that
    // only one daemon may run (a site's schedule, retention; `jobs.rs`).
    r#"
CREATE TABLE receiver_leases (
    webhook     TEXT PRIMARY KEY,
    worker      TEXT NOT NULL,
    lease_until TEXT NOT NULL
);
ALTER TABLE deliveries ADD COLUMN worker TEXT;
CREATE TABLE job_leases (
    job         TEXT NOT NULL,
    site        TEXT NOT NULL,
    worker      TEXT NOT NULL,
    lease_until TEXT NOT NULL,
    PRIMARY KEY (job, site)
);
"#,
];
