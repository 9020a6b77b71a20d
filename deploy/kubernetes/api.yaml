# The API: `cspm serve --no-workers` behind a Service on port 80.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: cspm-api
spec:
  replicas: 1
  selector:
    matchLabels: {app: cspm-api}
  template:
    metadata:
      labels: {app: cspm-api}
    spec:
      containers:
        - name: api
          image: registry.example.internal/cspm:latest
          args: ["serve", "--no-workers"]
          envFrom:
            - secretRef: {name: cspm}
          env:
            - {name: CSPM_SERVER_BIND, value: "0.0.0.0"}
          ports:
            - {name: http, containerPort: 8080}
          readinessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 5
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 20
          resources:
            requests: {cpu: 100m, memory: 64Mi}
---
apiVersion: v1
kind: Service
metadata:
  name: cspm-api
spec:
  selector: {app: cspm-api}
  ports:
    - {name: http, port: 80, targetPort: http}
