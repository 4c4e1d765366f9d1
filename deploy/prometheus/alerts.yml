# Prometheus alerting rules for scan2twin (issue 33). Load them with
#   rule_files: ["/etc/prometheus/scan2twin-alerts.yml"]
# and scrape the daemon's /metrics (at the root, no token needed):
#   - job_name: scan2twin
#     static_configs: [{targets: ["scan2twin-host:8077"]}]
# Every metric named here is one the daemon exposes (tests/deploy_monitoring.rs
# scrapes a real daemon and checks; `promtool check rules` and `promtool test
# rules deploy/prometheus/alerts.test.yml` check the rules themselves).
# Thresholds are examples: the overdue one matches `[schedule] overdue_after =
# "36h"`, the disk ones sit above the daemon's own guard (`[server]
# min_free_disk_gb = 1`, below which new scans wait in the inbox).
groups:
  - name: scan2twin
    rules:
      - alert: Scan2twinDown
        expr: up{job="scan2twin"} == 0
        for: 5m
        labels:
          severity: critical
        annotations:
          summary: "scan2twin on {{ $labels.instance }} does not answer /metrics"

      # The last processed scan, over three days so a restart (which starts the
      # gauge at 0) does not hide an older one; no scan in three days fires too.
      - alert: Scan2twinScanOverdue
        expr: time() - max_over_time(scan2twin_last_scan_timestamp_seconds[3d]) > 36 * 3600
        for: 15m
        labels:
          severity: warning
        annotations:
          summary: "no scan processed on {{ $labels.instance }} for more than 36 h"

      - alert: Scan2twinScanFailed
        expr: increase(scan2twin_scans_failed_total[1h]) > 0
        labels:
          severity: warning
        annotations:
          summary: "a scan was quarantined or given up on {{ $labels.instance }} (see var/quarantine/*.reason.txt)"

      # Scans keep arriving and none succeeds.
      - alert: Scan2twinScansFailing
        expr: increase(scan2twin_scans_failed_total[6h]) >= 2 and increase(scan2twin_scans_processed_total[6h]) < 1
        labels:
          severity: critical
        annotations:
          summary: "every scan of the last 6 h failed on {{ $labels.instance }}"

      # A scan waiting this long: no library, the disk guard, or a stuck worker.
      - alert: Scan2twinQueueStuck
        expr: scan2twin_queue_oldest_age_seconds > 3600
        for: 15m
        labels:
          severity: warning
        annotations:
          summary: "a scan has waited more than an hour in the queue on {{ $labels.instance }}"

      # A healthy receiver drains the outbox in seconds.
      - alert: Scan2twinWebhookBacklog
        expr: scan2twin_webhook_outbox{state="pending"} > 0
        for: 30m
        labels:
          severity: warning
        annotations:
          summary: "webhook deliveries pending for 30 min on {{ $labels.instance }}: a receiver is down"

      - alert: Scan2twinWebhookFailing
        expr: rate(scan2twin_webhook_failures_total[15m]) > 0 and rate(scan2twin_webhook_deliveries_total[15m]) == 0
        for: 15m
        labels:
          severity: warning
        annotations:
          summary: "every webhook delivery of the last 15 min failed on {{ $labels.instance }}"

      - alert: Scan2twinDiskLow
        expr: scan2twin_disk_free_bytes < 5e9
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "less than 5 GB free for the data folder on {{ $labels.instance }}"

      - alert: Scan2twinDiskCritical
        expr: scan2twin_disk_free_bytes < 1.5e9
        for: 5m
        labels:
          severity: critical
        annotations:
          summary: "less than 1.5 GB free on {{ $labels.instance }}: below 1 GB new scans wait in the inbox"

      - alert: Scan2twinDiskFillingUp
        expr: predict_linear(scan2twin_disk_free_bytes[6h], 3 * 86400) < 1e9
        for: 1h
        labels:
          severity: warning
        annotations:
          summary: "the data folder's disk on {{ $labels.instance }} fills up within 3 days at this rate (retention: [retention] keep_scans, keep_days)"

      - alert: Scan2twinFileDescriptors
        expr: process_open_fds / process_max_fds > 0.8
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "scan2twin on {{ $labels.instance }} uses more than 80 % of its file descriptors"
