# The shared folder every scan2twin pod mounts at /var/lib/scan2twin: scans/
# (read by whichever worker claims a scan), the model library and its files,
# quarantine/, the sites' inboxes (watched by the intake pod). It must be
# ReadWriteMany (NFS, CephFS, Azure Files, EFS, …): set storageClassName to such
# a class when the cluster's default is not one. Size: the scan files kept
# ([retention] keep_days) plus the library's prepared models.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: scan2twin-shared
spec:
  accessModes:
    - ReadWriteMany
  # storageClassName: nfs-client
  resources:
    requests:
      storage: 500Gi
