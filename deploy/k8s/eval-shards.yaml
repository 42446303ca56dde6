# A `marc eval` campaign as a Kubernetes Indexed Job: pod K (JOB_COMPLETION_INDEX) runs shard
# K of N and writes its shard file to a shared volume; eval-merge.yaml merges them afterwards.
#
#   kubectl apply -f deploy/k8s/eval-shards.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/marc-eval-shards
#   kubectl apply -f deploy/k8s/eval-merge.yaml
#
# The image holds a checkout of this repository at /opt/marc with the release binary built
# there (`cargo build --release`: it finds the shipped bundles in that checkout). Every pod
# runs the same image and the same variables; SHARDS must equal `completions`.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: marc-campaign
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 2Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: marc-eval-shards
spec:
  completionMode: Indexed
  completions: 100
  parallelism: 25
  # A failed shard is retried on its own (Kubernetes 1.29+; older clusters: backoffLimit).
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: eval
          image: marc:latest
          workingDir: /opt/marc
          env:
            - name: SHARDS
              value: "100"
            - name: EPISODES
              value: "100000"
            - name: SET
              value: "test"
            - name: TASK
              value: "all"
            - name: MODE
              value: "dynamic"
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              K="$JOB_COMPLETION_INDEX"
              part="/campaign/.shard-$K-of-$SHARDS.json.part"
              target/release/marc eval --task "$TASK" --episodes "$EPISODES" --set "$SET" \
                --mode "$MODE" --shard "$K/$SHARDS" --json "$part"
              # Renamed only once complete: a shard file that is there is a whole shard.
              mv "$part" "/campaign/shard-$K-of-$SHARDS.json"
          resources:
            requests:
              cpu: "1"
              memory: 2Gi
            limits:
              memory: 2Gi
          volumeMounts:
            - name: campaign
              mountPath: /campaign
      volumes:
        - name: campaign
          persistentVolumeClaim:
            claimName: marc-campaign
