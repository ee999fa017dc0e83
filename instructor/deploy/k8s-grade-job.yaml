# Grade one lab on Kubernetes: an Indexed Job, one pod per shard, then a merge Job.
#
#   kubectl apply -f instructor/deploy/k8s-grade-job.yaml -l step=grade
#   kubectl wait --for=condition=complete job/labkit-grade-lab04 --timeout=4h
#   kubectl apply -f instructor/deploy/k8s-grade-job.yaml -l step=merge
#
# Each pod gets JOB_COMPLETION_INDEX = 0 .. completions-1 from the Job controller and grades
# shard (index + 1) of `completions` into /grades/shard-K on a shared volume; a pod that
# fails is replaced with one of the same index, which resumes from the shard's journal.
# Keep SEED, LAB and `completions` (= N) the same in both Jobs. The image needs Python and
# labkit (pip install labkit); the grading sandbox needs user namespaces inside the pod
# (securityContext below; or run with --insecure when each pod is disposable and you trust
# the cluster's own isolation, as on Gradescope).
apiVersion: batch/v1
kind: Job
metadata:
  name: labkit-grade-lab04
  labels: {app: labkit, step: grade}
spec:
  completionMode: Indexed
  completions: 8          # N: the number of shards
  parallelism: 4          # pods at a time
  backoffLimit: 16
  template:
    metadata:
      labels: {app: labkit, step: grade}
    spec:
      restartPolicy: Never
      containers:
        - name: grade
          image: python:3.11-slim       # replace with an image that has labkit installed
          command: ["/bin/sh", "-c"]
          args:
            - >-
              K=$((JOB_COMPLETION_INDEX + 1)) &&
              labkit grade /submissions --lab "$LAB" --out "/grades/shard-$K"
              --seed "$SEED" --shard "$K/$N" --workers 2 --no-progress
          env:
            - {name: LAB, value: "04"}
            - {name: SEED, value: "2026"}
            - {name: N, value: "8"}     # = completions
          resources:
            requests: {cpu: "2", memory: 6Gi}
            limits: {memory: 8Gi}
          securityContext:
            seccompProfile: {type: Unconfined}   # unshare(2) for the grading sandbox
            appArmorProfile: {type: Unconfined}  # Kubernetes >= 1.30; else the annotation
          volumeMounts:
            - {name: submissions, mountPath: /submissions, readOnly: true}
            - {name: grades, mountPath: /grades}
      volumes:
        - name: submissions
          persistentVolumeClaim: {claimName: lab04-submissions}
        - name: grades
          persistentVolumeClaim: {claimName: lab04-grades}    # ReadWriteMany
---
apiVersion: batch/v1
kind: Job
metadata:
  name: labkit-merge-lab04
  labels: {app: labkit, step: merge}
spec:
  backoffLimit: 2
  template:
    metadata:
      labels: {app: labkit, step: merge}
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: python:3.11-slim       # the same image as above
          command: ["/bin/sh", "-c"]
          args:
            - >-
              labkit grade merge $(seq -f '/grades/shard-%g' 1 "$N") --out /grades/all &&
              labkit grade export /grades/all --format canvas --out /grades/all/canvas.csv &&
              labkit grade export /grades/all --format moodle --out /grades/all/moodle.csv
          env:
            - {name: N, value: "8"}
          volumeMounts:
            - {name: grades, mountPath: /grades}
      volumes:
        - name: grades
          persistentVolumeClaim: {claimName: lab04-grades}
