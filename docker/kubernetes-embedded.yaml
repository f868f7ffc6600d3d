# kubectl apply -f docker/kubernetes-embedded.yaml   (image: build docker/Dockerfile and push it as covplan:0.1.0)
# One replica on the embedded store (a SQLite file on a volume). For several replicas on
# PostgreSQL and Redis, see kubernetes.yaml.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: covplan-data
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 5Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: covplan
  labels: {app: covplan}
spec:
  replicas: 1            # one writer of the embedded SQLite store
  strategy: {type: Recreate}
  selector:
    matchLabels: {app: covplan}
  template:
    metadata:
      labels: {app: covplan}
    spec:
      securityContext:
        runAsUser: 10001
        runAsNonRoot: true
        fsGroup: 10001
      terminationGracePeriodSeconds: 15
      containers:
        - name: covplan-server
          image: covplan:0.1.0
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: http, containerPort: 8080}
          env:
            - {name: COVPLAN_HOST, value: "0.0.0.0"}
            - {name: COVPLAN_GRPC_PORT, value: "50051"}
            - {name: COVPLAN_HTTP_PORT, value: "8080"}
            - {name: COVPLAN_DATA_DIR, value: /var/lib/covplan}
            - {name: COVPLAN_DRAIN_SECONDS, value: "10"}
            # Keys from the Secret covplan-api-keys (a file "keys": <tenant> <role> sha256:<hex>).
            - {name: COVPLAN_API_KEYS, value: /etc/covplan/keys/keys}
            - {name: COVPLAN_INSECURE, value: "false"}
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            initialDelaySeconds: 20
            periodSeconds: 10
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {memory: 2Gi}
          volumeMounts:
            - {name: data, mountPath: /var/lib/covplan}
            - {name: api-keys, mountPath: /etc/covplan/keys, readOnly: true}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: covplan-data}
        - name: api-keys
          secret: {secretName: covplan-api-keys}
---
apiVersion: v1
kind: Service
metadata:
  name: covplan
spec:
  selector: {app: covplan}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
    - {name: http, port: 8080, targetPort: http}
