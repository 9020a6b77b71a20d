# Workers: `cspm worker`, scaled with `kubectl scale deployment cspm-worker
# --replicas=N`. Each pod runs one job per CPU of its limit (CSPM_WORKERS_COUNT).
# A pod that is evicted or killed loses nothing: its leases expire and the other
# workers rescue its jobs; on a normal stop (SIGTERM) it hands running jobs back.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: cspm-worker
spec:
  replicas: 2
  selector:
    matchLabels: {app: cspm-worker}
  template:
    metadata:
      labels: {app: cspm-worker}
    spec:
      # Longer than workers.shutdown_grace_s (5 s), so jobs are handed back cleanly.
      terminationGracePeriodSeconds: 30
      containers:
        - name: worker
          image: registry.example.internal/cspm:latest
          args: ["worker"]
          envFrom:
            - secretRef: {name: cspm}
          env:
            - {name: CSPM_WORKERS_COUNT, value: "2"}
          resources:
            requests: {cpu: "2", memory: 256Mi}
            limits: {cpu: "2", memory: 1Gi}
