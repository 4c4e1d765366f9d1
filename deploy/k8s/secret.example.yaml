# The Secret every scan2twin pod reads: its three keys and what they hold. It is NOT
# in kustomization.yaml — `kubectl apply -k deploy/k8s` must never put these
# placeholders ("CHANGE-ME…", example.invalid) over the real Secret. Create the real
# one once per namespace, before or after the apply (the pods wait for it), from
# values that never go into git:
#   kubectl create secret generic scan2twin \
#     --from-literal=store-url='postgres://scan2twin@db.plant.example:5432/twin' \
#     --from-file=db-password=./db_password \
#     --from-literal=server-token="$(openssl rand -hex 32)"
# (or fill in a copy of this file outside the repository: kubectl apply -f COPY).
# deploy/check_fleet.py validates this file and fails when a value here is not a placeholder.
apiVersion: v1
kind: Secret
metadata:
  name: scan2twin
type: Opaque
stringData:
  # The twin's database (SCAN2TWIN_STORE_URL; overrides [store] url): an
  # in-cluster service or an external server. No password in it.
  store-url: "postgres://scan2twin@postgres.example.invalid:5432/twin"
  # The database password: mounted as /run/secrets/db_password ([store] password_file).
  db-password: "CHANGE-ME-database-password"
  # The API's bearer token (SCAN2TWIN_SERVER_TOKEN): openssl rand -hex 32.
  server-token: "CHANGE-ME-openssl-rand-hex-32"
