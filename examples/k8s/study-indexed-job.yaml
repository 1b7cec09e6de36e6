# A suspgpu study on Kubernetes: an Indexed Job runs one pod per shard, each writing its own
# folder on a shared volume; a second Job merges the shards into the unsharded study's results.
#
#   kubectl apply -f examples/k8s/study-indexed-job.yaml          # volume + shards + merge
#   kubectl wait --for=condition=complete job/suspgpu-merge --timeout=2h
#
# How the pieces fit:
# - `completionMode: Indexed` gives every pod JOB_COMPLETION_INDEX = 0 .. completions-1, and
#   `suspgpu run --shard --shards N` reads K from it. Keep `completions` and `--shards` equal.
# - Every shard must get the same study flags (merge refuses shards of another study), so they
#   live once, in the ConfigMap below.
# - The volume must be mountable by several pods at once (ReadWriteMany: NFS, CephFS, a cloud
#   file store, ...). Set storageClassName to such a class on your cluster.
# - Kubernetes has no "run after that Job succeeded" like Slurm's afterok, so the merge Job
#   waits in an init container until all N shards have a results.json, and fails after its
#   deadline. If you run the Jobs from a pipeline instead, delete the merge Job here and run
#     kubectl wait --for=condition=complete job/suspgpu-study --timeout=2h &&
#     kubectl apply -f merge-job.yaml
# - A shard that fails is retried (backoffLimitPerIndex) in a new pod; --force lets it replace
#   the folder its failed attempt left.
# - Image: any image with the suspgpu binary on PATH (for --backend gpu, also a Vulkan driver;
#   add `resources.limits: {nvidia.com/gpu: 1}` to the shard container).
#
# Not tested here (no cluster); checked as YAML only. Adapt names, image, sizes and class.
apiVersion: v1
kind: ConfigMap
metadata:
  name: suspgpu-study
data:
  # Number of shards: the Indexed Job's completions must be the same number.
  SHARDS: "4"
  # The study's flags, split on spaces, the same for every shard.
  SUSPGPU_ARGS: "--speeds 10:30 --backend cpu"
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: suspgpu-results
spec:
  accessModes: [ReadWriteMany]
  # storageClassName: nfs-client
  resources:
    requests:
      storage: 1Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: suspgpu-study
spec:
  completionMode: Indexed
  completions: 4          # = SHARDS
  parallelism: 4          # how many shards run at once
  backoffLimitPerIndex: 2 # retries per shard (Kubernetes >= 1.29; else use backoffLimit)
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: ghcr.io/example/suspgpu:latest # your image with suspgpu on PATH
          envFrom:
            - configMapRef:
                name: suspgpu-study
          command: ["/bin/sh", "-c"]
          # $SUSPGPU_ARGS unquoted on purpose: it is a list of flags.
          args:
            - >-
              mkdir -p /results &&
              exec suspgpu run $SUSPGPU_ARGS --shard --shards "$SHARDS" --force
              -o "/results/shard-$JOB_COMPLETION_INDEX"
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: suspgpu-results
---
apiVersion: batch/v1
kind: Job
metadata:
  name: suspgpu-merge
spec:
  backoffLimit: 2
  activeDeadlineSeconds: 7200 # give up if the shards are not all done within 2 h
  template:
    spec:
      restartPolicy: Never
      initContainers:
        # Waits until every shard folder has its results.json (suspgpu writes a study's files
        # into place as a set, so a results.json means that shard is complete).
        - name: wait-for-shards
          image: busybox:1.36
          envFrom:
            - configMapRef:
                name: suspgpu-study
          command: ["/bin/sh", "-c"]
          args:
            - >-
              until [ "$(ls /results/shard-*/results.json 2>/dev/null | wc -l)" -ge "$SHARDS" ];
              do sleep 10; done
          volumeMounts:
            - name: results
              mountPath: /results
      containers:
        - name: merge
          image: ghcr.io/example/suspgpu:latest
          command: ["/bin/sh", "-c"]
          args:
            - exec suspgpu merge /results/shard-* -o /results/merged
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: suspgpu-results
