# The database URL and the API token. Edit, then: kubectl apply -f secret.yaml
# (or create it without a file: kubectl create secret generic cspm
#  --from-literal=CSPM_DATABASE_URL=postgres://... --from-literal=CSPM_TOKEN=...).
apiVersion: v1
kind: Secret
metadata:
  name: cspm
type: Opaque
stringData:
  CSPM_DATABASE_URL: postgres://cspm:CHANGE-ME@postgres.example.internal:5432/cspm
  CSPM_TOKEN: CHANGE-ME
