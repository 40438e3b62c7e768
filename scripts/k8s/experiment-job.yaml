# A wbhold experiment as a Kubernetes Indexed Job: pod i (JOB_COMPLETION_INDEX, 0-based) runs
# shard i+1 of SHARDS and writes it to the shared volume. When the Job is complete, run
# merge-job.yaml to join the shards (see docs/cluster.md):
#
#   kubectl apply -f scripts/k8s/experiment-job.yaml
#   kubectl wait --for=condition=complete --timeout=2h job/wbhold-grasp-place
#   kubectl apply -f scripts/k8s/merge-job.yaml
#
# The image is yours to build (docs/cluster.md): wbhold on PATH and the setup's .deps/ (MuJoCo's
# library, the robot models, the policy weights) in its working directory. HOMIE's weights are
# CC BY-NC 4.0: keep such an image in a private registry. `completions`, `parallelism` and
# SHARDS must be the same number; the volume must be ReadWriteMany.
apiVersion: batch/v1
kind: Job
metadata:
  name: wbhold-grasp-place
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.org/wbhold:latest
          workingDir: /opt/wbhold
          env:
            - name: SHARDS
              value: "8"
          command: ["sh", "-c"]
          args:
            - >-
              k=$((JOB_COMPLETION_INDEX + 1)) &&
              exec wbhold experiment grasp-place --shard "$k/$SHARDS" --threads 2
              --out "/results/grasp-place/shard-$k-of-$SHARDS"
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: results, mountPath: /results}
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: wbhold-results
