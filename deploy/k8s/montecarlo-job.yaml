# An apsis Monte Carlo study as a Kubernetes Indexed Job: completion index I (0-based)
# runs `apsis montecarlo PROBLEM --shard (I+1)/N`, then a second Job merges the N
# shard files (deploy/k8s/README.md). NOT TESTED: no Kubernetes cluster can run on the
# machines this repository is developed on. The Slurm version (deploy/slurm/) is
# tested for real by deploy/slurm/test-local.sh.
#
# Needs: an image with the `apsis` binary and the repository's problems/ (IMAGE below;
# deploy/k8s/README.md builds one), and a ReadWriteMany volume (PVC `apsis-results`)
# that every pod mounts at /results.
apiVersion: batch/v1
kind: Job
metadata:
  name: apsis-mc
  labels: {app: apsis, study: fermi-2022-appendix-a-mc}
spec:
  completionMode: Indexed
  completions: 4          # N, the number of shards; keep SHARDS below equal
  parallelism: 4
  backoffLimitPerIndex: 2 # a failed shard is retried on its own (Kubernetes >= 1.29)
  template:
    metadata:
      labels: {app: apsis}
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: IMAGE        # e.g. registry.example.org/apsis:0.1.0
          env:
            - {name: SHARDS, value: "4"}
            - {name: PROBLEM, value: /opt/apsis/problems/fermi-2022-appendix-a-mc.toml}
            - {name: RAYON_NUM_THREADS, value: "2"}
          command: ["/bin/sh", "-c"]
          args:
            - >-
              K=$((JOB_COMPLETION_INDEX + 1)) &&
              exec apsis montecarlo "$PROBLEM" --shard "$K/$SHARDS"
              -o "/results/shard-$K" --quiet --force
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {cpu: "2", memory: 2Gi}
          volumeMounts:
            - {name: results, mountPath: /results}
      volumes:
        - name: results
          persistentVolumeClaim: {claimName: apsis-results}
---
# The merge, applied after `kubectl wait --for=condition=complete job/apsis-mc`
# (Kubernetes has no dependency between Jobs). The merge refuses a set with a missing
# or repeated shard, naming it.
apiVersion: batch/v1
kind: Job
metadata:
  name: apsis-mc-merge
  labels: {app: apsis, study: fermi-2022-appendix-a-mc}
  annotations:
    apsis/apply-after: "job/apsis-mc complete"
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: IMAGE
          env:
            - {name: SHARDS, value: "4"}
            - {name: PROBLEM, value: /opt/apsis/problems/fermi-2022-appendix-a-mc.toml}
          command: ["/bin/sh", "-c"]
          args:
            - >-
              files="" &&
              for K in $(seq 1 "$SHARDS"); do files="$files /results/shard-$K/trials-shard-$K-of-$SHARDS.csv"; done &&
              apsis montecarlo-merge $files --problem "$PROBLEM" -o /results/merged --quiet --force &&
              sha256sum /results/merged/trials.csv
          volumeMounts:
            - {name: results, mountPath: /results}
      volumes:
        - name: results
          persistentVolumeClaim: {claimName: apsis-results}
