# Unit tests of alerts.yml: `promtool test rules deploy/prometheus/alerts.test.yml`
# (tests/deploy_monitoring.rs runs it when promtool is installed). Each alert
# is shown quiet on healthy series and firing on the failure it names.
rule_files:
  - alerts.yml
evaluation_interval: 5m
tests:
  # A scan every 12 h, then none: overdue 36 h after the last one, also across
  # a restart (the gauge starts again at 0).
  - interval: 1h
    input_series:
      - series: 'scan2twin_last_scan_timestamp_seconds{job="scan2twin",instance="a"}'
        # t = 0 h … 9 h: scans at 0 h and 3 h; restart at 6 h (gauge 0); nothing after.
        values: '0 0 0 10800 10800 10800 0 0 0 0 _x40'
    alert_rule_test:
      - eval_time: 30h
        alertname: Scan2twinScanOverdue
        exp_alerts: []
      - eval_time: 40h
        alertname: Scan2twinScanOverdue
        exp_alerts:
          - exp_labels: {severity: warning, job: scan2twin, instance: a}
            exp_annotations:
              summary: "no scan processed on a for more than 36 h"

  - interval: 1m
    input_series:
      - series: 'scan2twin_scans_failed_total{job="scan2twin",instance="a"}'
        values: '0x60 1x60 2x60 3x300'
      - series: 'scan2twin_scans_processed_total{job="scan2twin",instance="a"}'
        values: '5x480'
      - series: 'scan2twin_disk_free_bytes{job="scan2twin",instance="a"}'
        # 20 GB, then 4 GB, then 1 GB.
        values: '20e9x60 4e9x60 1e9x60'
      - series: 'scan2twin_webhook_outbox{job="scan2twin",instance="a",state="pending"}'
        # drained at once, then stuck at 7 from minute 60.
        values: '3 0x58 7x120'
    alert_rule_test:
      - eval_time: 30m
        alertname: Scan2twinScanFailed
        exp_alerts: []
      - eval_time: 70m
        alertname: Scan2twinScanFailed
        exp_alerts:
          - exp_labels: {severity: warning, job: scan2twin, instance: a}
            exp_annotations:
              summary: "a scan was quarantined or given up on a (see var/quarantine/*.reason.txt)"
      - eval_time: 470m
        alertname: Scan2twinScansFailing
        exp_alerts:
          - exp_labels: {severity: critical, job: scan2twin, instance: a}
            exp_annotations:
              summary: "every scan of the last 6 h failed on a"
      - eval_time: 30m
        alertname: Scan2twinDiskLow
        exp_alerts: []
      - eval_time: 100m
        alertname: Scan2twinDiskLow
        exp_alerts:
          - exp_labels: {severity: warning, job: scan2twin, instance: a}
            exp_annotations:
              summary: "less than 5 GB free for the data folder on a"
      - eval_time: 100m
        alertname: Scan2twinDiskCritical
        exp_alerts: []
      - eval_time: 150m
        alertname: Scan2twinDiskCritical
        exp_alerts:
          - exp_labels: {severity: critical, job: scan2twin, instance: a}
            exp_annotations:
              summary: "less than 1.5 GB free on a: below 1 GB new scans wait in the inbox"
      - eval_time: 50m
        alertname: Scan2twinWebhookBacklog
        exp_alerts: []
      - eval_time: 100m
        alertname: Scan2twinWebhookBacklog
        exp_alerts:
          - exp_labels: {severity: warning, job: scan2twin, instance: a, state: pending}
            exp_annotations:
              summary: "webhook deliveries pending for 30 min on a: a receiver is down"
