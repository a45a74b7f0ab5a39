# One sweep split over a Kubernetes Indexed Job: one shard per pod (not one case per pod).
# Pod k (JOB_COMPLETION_INDEX = 0 ... completions-1) runs shard k+1 of SHARDS, the contiguous
# block of case ids of that shard, into results/<name>/shard-<k+1>-of-<SHARDS>/ on a shared
# volume. A pod that fails is started again (at most backoffLimitPerIndex times) and resumes
# its shard where it stopped; a pod evicted or preempted (rideopt finishes its batch on the
# SIGTERM and exits 130) is started again without counting against that limit
# (podFailurePolicy, condition DisruptionTarget). backoffLimitPerIndex needs Kubernetes 1.29+
# (podFailurePolicy 1.26+). When the Job is complete, join the shards (on any machine that
# mounts the volume):
#
#   kubectl apply -f configs/sweeps/k8s-indexed-job.yaml
#   rideopt merge results/all-trains-sobol/shard-*-of-16     # -> results/all-trains-sobol/
#
# Keep SHARDS equal to completions. The image needs rideopt on PATH and the plan (and any
# vehicle or track files it names) under workingDir. configs/sweeps/smoke-test.sh runs the
# container's command below with a faked JOB_COMPLETION_INDEX.
apiVersion: batch/v1
kind: Job
metadata:
  name: rideopt-sweep
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 3
  podFailurePolicy:
    rules:
      - action: Ignore
        onPodConditions:
          - type: DisruptionTarget
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: rideopt:latest
          workingDir: /opt/rideopt
          env:
            - name: PLAN
              value: configs/sweeps/all-trains-sobol.toml
            - name: SHARDS
              value: "16"
            - name: JOBS
              value: "8"
          command: ["/bin/sh", "-c"]
          args:
            # exec: rideopt replaces the shell as the container's PID 1, so it receives the
            # SIGTERM of an eviction (a shell as PID 1 ignores it, and the pod is killed at the
            # end of its grace period instead).
            - 'exec rideopt sweep "$PLAN" --shard "$((JOB_COMPLETION_INDEX + 1))/$SHARDS" --jobs "$JOBS" --format parquet --quiet'
          resources:
            requests:
              cpu: "8"
              memory: 1Gi
          volumeMounts:
            - name: results
              mountPath: /opt/rideopt/results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: rideopt-results
