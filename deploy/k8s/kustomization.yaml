# scan2twin for a fleet on Kubernetes (no namespace here: `kubectl apply -k
# deploy/k8s -n scan2twin`, or set one in an overlay). Read deploy/README.md
# ("Fleet", "Kubernetes") first: it needs a ReadWriteMany storage class and a
# PostgreSQL server, and the Secret `scan2twin` made by hand (secret.example.yaml
# shows its keys; it is not listed below, so an apply never overwrites it).
# Checked by deploy/check_fleet.py (run by .ci/run and deploy/check.sh): every
# manifest against the Kubernetes schemas (kubernetes-validate, offline, strict),
# and what the fleet needs.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: scan2twin
resources:
  - configmap.yaml
  - pvc.yaml
  - intake.yaml
  - workers.yaml
  - service.yaml
# The image built from deploy/Dockerfile, pushed to your registry.
images:
  - name: scan2twin
    newName: registry.example.invalid/scan2twin
    newTag: latest
