# A sweep split over a Kubernetes indexed Job: completions = shards, each pod
# runs shard JOB_COMPLETION_INDEX of HEXSWEEP_SHARDS into a shared volume;
# a second Job merges them once the first has completed:
#
#   kubectl apply -f configs/cluster/k8s-indexed-job.yaml
#   kubectl wait --for=condition=complete job/hexsweep-shards --timeout=2h
#   kubectl apply -f configs/cluster/k8s-merge-job.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: hexsweep-shards
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: hexsweep
          image: hexsweep:latest        # an image with the hexsweep binary and a Vulkan driver
          command: ["hexsweep", "sweep", "/configs/landscape-kf.toml", "--out", "/results/landscape-kf",
                    "--backend", "auto", "--yes", "--resume"]
          env:
            - name: HEXSWEEP_SHARDS     # the shard count; JOB_COMPLETION_INDEX is set by Kubernetes
              value: "8"
          resources:
            limits:
              nvidia.com/gpu: 1
          volumeMounts:
            - { name: results, mountPath: /results }
            - { name: configs, mountPath: /configs }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: hexsweep-results }
        - name: configs
          configMap: { name: hexsweep-configs }
