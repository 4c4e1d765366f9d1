# The workers: take scans from the shared queue (PostgreSQL) and serve the API
# and the dashboard (worker.toml). Scale with `kubectl scale deployment/
# scan2twin-worker --replicas=N`: each pod's name is its worker id. The inboxes,
# schedules, webhooks and retention are the intake pod's (intake.yaml).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: scan2twin-worker
  labels:
    app.kubernetes.io/name: scan2twin
    app.kubernetes.io/component: worker
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: scan2twin
      app.kubernetes.io/component: worker
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 1
      maxSurge: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: scan2twin
        app.kubernetes.io/component: worker
    spec:
      # SIGTERM: the scan in progress finishes first (a kill mid-scan is safe too:
      # its lease ends and another worker takes the scan).
      terminationGracePeriodSeconds: 300
      # The daemon does not talk to the Kubernetes API.
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        fsGroupChangePolicy: OnRootMismatch
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: scan2twin
          image: scan2twin
          args: ["serve"]
          env:
            # [worker] id: the pod's name, unique while it runs.
            - name: SCAN2TWIN_WORKER_ID
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            - name: SCAN2TWIN_STORE_URL
              valueFrom:
                secretKeyRef:
                  name: scan2twin
                  key: store-url
            - name: SCAN2TWIN_SERVER_TOKEN
              valueFrom:
                secretKeyRef:
                  name: scan2twin
                  key: server-token
          ports:
            - name: http
              containerPort: 8077
          # /livez answers as soon as the listener is up, also while the model
          # bank warms; /readyz says 503 until the store, the library and the
          # disk check pass.
          startupProbe:
            httpGet:
              path: /livez
              port: http
            periodSeconds: 5
            failureThreshold: 60
          livenessProbe:
            httpGet:
              path: /livez
              port: http
            periodSeconds: 20
            timeoutSeconds: 5
            failureThreshold: 3
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          # A scan's points and the model bank: size memory to the largest scan
          # (docs/benchmarks.md); the same 8 GiB as the systemd unit's MemoryMax=.
          resources:
            requests:
              cpu: "1"
              memory: 4Gi
            limits:
              memory: 8Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: config
              mountPath: /etc/scan2twin
              readOnly: true
            - name: db-password
              mountPath: /run/secrets
              readOnly: true
            - name: shared
              mountPath: /var/lib/scan2twin
            # Uploads in progress are named after the process id (1 in every
            # container): each pod keeps its own.
            - name: uploads
              mountPath: /var/lib/scan2twin/uploads
            # worker.toml's inboxes: empty folders of this pod, watched by no one else.
            - name: standby
              mountPath: /var/lib/scan2twin-standby
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: config
          configMap:
            name: scan2twin-config
            items:
              - key: worker.toml
                path: scan2twin.toml
        - name: db-password
          secret:
            secretName: scan2twin
            defaultMode: 0440
            items:
              - key: db-password
                path: db_password
        - name: shared
          persistentVolumeClaim:
            claimName: scan2twin-shared
        - name: uploads
          emptyDir:
            sizeLimit: 8Gi
        - name: standby
          emptyDir:
            medium: Memory
            sizeLimit: 1Mi
        - name: tmp
          emptyDir:
            medium: Memory
            sizeLimit: 256Mi
