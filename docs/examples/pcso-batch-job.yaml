# Bake an asset library as a Kubernetes Indexed Job: one pod per shard, over a shared volume
# (a ReadWriteMany PersistentVolumeClaim: NFS, CephFS, EFS, Filestore, ...).
#
#   kubectl apply -f docs/examples/pcso-batch-job.yaml
#
# Each pod gets JOB_COMPLETION_INDEX from the Job controller; Kubernetes does not tell the pod
# the number of completions, so PCSO_SHARD_COUNT repeats it. Rerunning the Job (delete and
# apply again) is always safe: up-to-date assets are skipped.
apiVersion: batch/v1
kind: Job
metadata:
  name: pcso-batch
spec:
  completionMode: Indexed
  completions: 16                  # shard count: keep PCSO_SHARD_COUNT below equal to it
  parallelism: 16
  # Kubernetes 1.29+: retry a pod that crashed or was evicted (pcso resumes where it was
  # killed), but not one that exited 1 (some assets failed: retrying the same meshes fails the
  # same way; see the report) or 2 (usage error). On older clusters remove these two fields
  # and keep backoffLimit.
  backoffLimitPerIndex: 3
  podFailurePolicy:
    rules:
      - action: FailIndex
        onExitCodes:
          containerName: pcso
          operator: In
          values: [1, 2]
  backoffLimit: 48
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: pcso
          image: registry.example.com/pcso:0.1.0
          command: ["/bin/sh", "-c"]
          args:
            - >-
              mkdir -p /library/baked-reports &&
              exec pcso batch /library/assets -o /library/baked
              --jobs 4 --threads 4 --quiet
              --report /library/baked-reports/shard-${JOB_COMPLETION_INDEX}.json
          env:
            - name: PCSO_SHARD_COUNT
              value: "16"          # = spec.completions
          resources:
            requests:
              cpu: "4"
              memory: 8Gi          # about --jobs x (largest mesh + its bake), see docs/batch.md
            limits:
              memory: 8Gi
          volumeMounts:
            - name: library
              mountPath: /library
      volumes:
        - name: library
          persistentVolumeClaim:
            claimName: asset-library
