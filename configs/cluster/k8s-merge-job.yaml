# Merges the shards written by k8s-indexed-job.yaml (run it once that Job has
# completed): checks every shard is present, complete and from the same
# config, then writes results.csv, manifest.json and the plots.
apiVersion: batch/v1
kind: Job
metadata:
  name: hexsweep-merge
spec:
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: hexsweep:latest
          command: ["hexsweep", "merge", "/results/landscape-kf"]
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: hexsweep-results }
