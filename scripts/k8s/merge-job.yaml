# Join the shards experiment-job.yaml wrote into one result (results.json, .md, .csv, plots:
# byte-identical to an unsharded run). Apply it once that Job is complete; SHARDS as there.
apiVersion: batch/v1
kind: Job
metadata:
  name: wbhold-grasp-place-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.org/wbhold:latest
          workingDir: /opt/wbhold
          env:
            - name: SHARDS
              value: "8"
          command: ["sh", "-c"]
          args:
            - >-
              set -- &&
              for k in $(seq 1 "$SHARDS"); do set -- "$@" "/results/grasp-place/shard-$k-of-$SHARDS"; done &&
              exec wbhold report merge "$@" --out /results/grasp-place/merged
          volumeMounts:
            - {name: results, mountPath: /results}
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: wbhold-results
