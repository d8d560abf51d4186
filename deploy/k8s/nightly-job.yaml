# The nightly fleet as a Kubernetes Indexed Job: N pods (completions = parallelism = 4)
# share one volume; pod K (JOB_COMPLETION_INDEX, 0-based as --shard expects) processes
# shard K/4 of /data/sessions into the one dataset /data/dataset.
#
#   kubectl apply -f deploy/k8s/nightly-job.yaml      # or a CronJob with this jobTemplate
#
# Guarantees (the same code paths as the Slurm array, deploy/slurm/nightly.sbatch, whose
# tests in tests/slurm.rs run on a local Slurm; this manifest itself is not run by the tests):
# - the N pods run concurrently on one root and give the tables of one `--jobs 1` run:
#   shards are disjoint (FNV-1a of robot/date/session mod N), each session has its own work
#   folder and partitions, every file is written to a temporary name and renamed;
# - a pod killed mid-run (OOM, eviction, a lost node) and restarted or recreated for its
#   index resumes: finished sessions are skipped as unchanged, the session it was in
#   reruns, temporary files it left are swept;
# - two Jobs over one volume at once (a night that overran into the next) never process a
#   session together: a per-session flock in /data/dataset/_runs/…; the later one defers a
#   locked session and waits for it at the end (`--if-locked skip` leaves it instead),
#   logged. The volume's file system must honour flock across nodes (NFSv4 does;
#   a ReadWriteMany volume is needed for pods on several nodes);
# - /data/dataset/sessions/… records per session the shard, the job name (JOB_NAME below),
#   the completion index, the pod's host name, pid and start/end times.
apiVersion: batch/v1
kind: Job
metadata:
  name: poecal-nightly
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 8
  template:
    spec:
      restartPolicy: OnFailure        # a rerun resumes: finished sessions are skipped
      containers:
        - name: poecal
          image: registry.example/poecal:0.1.0
          command: ["sh", "-c"]
          args:
            - >-
              poecal run pipelines/nightly.toml --sessions /data/sessions --out /data/dataset
              --shard $JOB_COMPLETION_INDEX/4 --jobs 2 -q
          env:
            - name: JOB_NAME            # recorded as job_id in the sessions table
              valueFrom:
                fieldRef:
                  fieldPath: metadata.labels['job-name']
          resources:
            requests: {cpu: "2", memory: 1Gi}
          volumeMounts: [{name: data, mountPath: /data}]
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: calibration-data}
