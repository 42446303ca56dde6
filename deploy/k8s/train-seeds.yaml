# Training seeds as a Kubernetes Indexed Job: pod K trains TASK with run seed K + 1 into
# /campaign/runs/TASK-seedS (checkpoint.json, log.csv, learning curves). Each pod is an
# independent `marc train --seed S --out DIR` run; the same seed gives the same bits anywhere.
# Uses the volume of eval-shards.yaml.
apiVersion: batch/v1
kind: Job
metadata:
  name: marc-train-seeds
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: train
          image: marc:latest
          workingDir: /opt/marc
          env:
            - name: TASK
              value: "bolt-pick-place"
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              SEED=$((JOB_COMPLETION_INDEX + 1))
              target/release/marc train --task "$TASK" --seed "$SEED" \
                --out "/campaign/runs/$TASK-seed$SEED"
          resources:
            requests:
              # The shipped configs train on 2 threads (the bits do not depend on it).
              cpu: "2"
              memory: 4Gi
          volumeMounts:
            - name: campaign
              mountPath: /campaign
      volumes:
        - name: campaign
          persistentVolumeClaim:
            claimName: marc-campaign
