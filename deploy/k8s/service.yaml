# Every scan2twin pod (the intake and the workers) behind one address: each
# serves the whole API and the dashboard. Put an Ingress with TLS in front, with
# response buffering off for /api/v1/events and /api/v1/sites/*/events
# (server-sent events) and no body size limit below [server] max_upload_mb.
apiVersion: v1
kind: Service
metadata:
  name: scan2twin
spec:
  selector:
    app.kubernetes.io/name: scan2twin
  ports:
    - name: http
      port: 8077
      targetPort: http
