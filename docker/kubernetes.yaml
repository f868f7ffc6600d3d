# kubectl apply -f docker/kubernetes.yaml   (image: build docker/Dockerfile and push it as covplan:0.1.0)
# Three replicas of covplan-server sharing one PostgreSQL database and one Redis: any replica
# serves any session (frames and calls relayed over Redis), and when a replica dies or drains,
# another takes its sessions over within 3 s. PostgreSQL and Redis are yours to run (a managed
# database, an operator); this file only needs their addresses:
#   kubectl create secret generic covplan-store \
#     --from-literal=url='postgresql://covplan:PASSWORD@postgres.example:5432/covplan'
#   kubectl create secret generic covplan-api-keys --from-file=keys=./keys
# and the ConfigMap below names Redis. For one replica on the embedded store, see
# kubernetes-embedded.yaml.
apiVersion: v1
kind: ConfigMap
metadata:
  name: covplan-relay
data:
  redis: "redis.default.svc.cluster.local:6379"
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: covplan
  labels: {app: covplan}
spec:
  replicas: 3
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 1, maxSurge: 1}  # a drained replica hands its sessions over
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
      affinity:
        podAntiAffinity:  # replicas on different nodes where there are enough
          preferredDuringSchedulingIgnoredDuringExecution:
            - weight: 100
              podAffinityTerm:
                labelSelector:
                  matchLabels: {app: covplan}
                topologyKey: kubernetes.io/hostname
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
            - {name: COVPLAN_DATA_DIR, value: /var/lib/covplan}  # unused by the shared store
            - {name: COVPLAN_DRAIN_SECONDS, value: "10"}
            - name: COVPLAN_STORE
              valueFrom:
                secretKeyRef: {name: covplan-store, key: url}
            - name: COVPLAN_REDIS
              valueFrom:
                configMapKeyRef: {name: covplan-relay, key: redis}
            # Keys from the Secret covplan-api-keys (a file "keys": <tenant> <role> sha256:<hex>).
            - {name: COVPLAN_API_KEYS, value: /etc/covplan/keys/keys}
            - {name: COVPLAN_INSECURE, value: "false"}
          # Ready once the stored sessions are resumed, and only while the database answers
          # (503 STORE_UNAVAILABLE otherwise): the Service sends nothing to a replica cut off from it.
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 2
            failureThreshold: 2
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
          emptyDir: {}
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
