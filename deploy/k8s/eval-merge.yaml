# Merges the shard files of eval-shards.yaml into the run's table (/campaign/table.md) and
# JSON (/campaign/table.json), as a single `marc eval` run prints and writes them. Apply it
# once that Job is complete; `marc eval merge` refuses a missing, repeated or foreign shard.
apiVersion: batch/v1
kind: Job
metadata:
  name: marc-eval-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: marc:latest
          workingDir: /opt/marc
          env:
            - name: SHARDS
              value: "100"
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              target/release/marc eval merge /campaign/shard-*-of-"$SHARDS".json \
                --json /campaign/table.json > /campaign/table.md
              cat /campaign/table.md
          resources:
            requests:
              cpu: "1"
              memory: 8Gi
          volumeMounts:
            - name: campaign
              mountPath: /campaign
      volumes:
        - name: campaign
          persistentVolumeClaim:
            claimName: marc-campaign
