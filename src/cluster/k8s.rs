//! `quintet k8s manifest`: the same shards as a Kubernetes Indexed Job. Pod I runs
//! `quintet generate --shard I/N` (its index from `JOB_COMPLETION_INDEX`) into a shared
//! volume; a second Job, applied after the first completes, finalizes. quintet cannot run a
//! cluster here, so these manifests are written and checked for their fields, not run.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// Options of `quintet k8s manifest`.
#[derive(Debug, Clone)]
pub struct ManifestOptions {
    /// The recipe's path inside the container (on the volume or in the image).
    pub recipe: PathBuf,
    /// The dataset's path inside the container: under `mount_path`, on the volume.
    pub out: PathBuf,
    /// Where the manifests are written on this machine.
    pub dir: PathBuf,
    pub tasks: u32,
    /// Pods at once [default: all of them].
    pub parallelism: Option<u32>,
    pub image: String,
    pub volume_claim: String,
    pub mount_path: PathBuf,
    /// The Job's name (a DNS label).
    pub name: String,
    /// The quintet binary inside the image.
    pub quintet: String,
    /// CPU and memory requests per pod, e.g. `8` and `16Gi`.
    pub cpu: Option<String>,
    pub memory: Option<String>,
    /// Renderer workers per pod (`generate --jobs`).
    pub jobs: usize,
    /// Restarts of a failing pod before the Job gives up (each restart resumes).
    pub backoff_limit: Option<u32>,
}

/// The files written.
#[derive(Debug, Clone)]
pub struct Manifests {
    pub job: PathBuf,
    pub finalize: PathBuf,
}

fn yaml_string(text: &str) -> String {
    serde_json::to_string(text).expect("a string serializes") // a JSON string is a YAML string
}

fn resources(options: &ManifestOptions) -> String {
    let mut requests = String::new();
    if let Some(cpu) = &options.cpu {
        let _ = writeln!(requests, "              cpu: {}", yaml_string(cpu));
    }
    if let Some(memory) = &options.memory {
        let _ = writeln!(requests, "              memory: {}", yaml_string(memory));
    }
    if requests.is_empty() {
        String::new()
    } else {
        format!("          resources:\n            requests:\n{requests}")
    }
}

fn volume(options: &ManifestOptions) -> (String, String) {
    let mount = format!(
        "          volumeMounts:\n            - name: data\n              mountPath: {}\n",
        yaml_string(&options.mount_path.to_string_lossy())
    );
    let volumes = format!(
        "      volumes:\n        - name: data\n          persistentVolumeClaim:\n            claimName: {}\n",
        yaml_string(&options.volume_claim)
    );
    (mount, volumes)
}

/// The Indexed Job's YAML.
pub fn job_yaml(options: &ManifestOptions) -> String {
    let n = options.tasks;
    let parallelism = options.parallelism.unwrap_or(n).clamp(1, n);
    let backoff = options.backoff_limit.unwrap_or(3 * n);
    let (mount, volumes) = volume(options);
    let args = [
        "generate".to_string(),
        "--recipe".into(),
        options.recipe.to_string_lossy().into_owned(),
        "--out".into(),
        options.out.to_string_lossy().into_owned(),
        "--shard".into(),
        format!("$(JOB_COMPLETION_INDEX)/{n}"),
        "--jobs".into(),
        options.jobs.max(1).to_string(),
        "--no-finalize".into(),
    ];
    let args: String = args.iter().map(|a| format!("            - {}\n", yaml_string(a))).collect();
    format!(
        r#"# quintet {version}: shards of a dataset as a Kubernetes Indexed Job, written by `quintet k8s manifest`.
# Pod I (its completion index, 0 … {last}) runs `quintet generate --shard I/{n}`: the variants whose
# global index is I mod {n}, into {out} on the volume claim {claim} (ReadWriteMany: every pod
# writes there). You supply the image ({image}: quintet and its Mitsuba environment, see
# docs/cluster.md) and the claim, with the recipe (and its scenes) at {recipe}.
#   kubectl apply -f job.yaml
#   kubectl wait --for=condition=complete --timeout=-1s job/{name}
#   kubectl apply -f finalize-job.yaml   # manifest.jsonl, rejected.jsonl, dataset.json
# A pod that fails restarts (restartPolicy OnFailure) and resumes: what it completed is kept.
# After the Job gives up, `kubectl delete job {name}` and apply it again: finished variants
# are skipped.
apiVersion: batch/v1
kind: Job
metadata:
  name: {name}
  labels:
    app.kubernetes.io/name: quintet
spec:
  completionMode: Indexed
  completions: {n}
  parallelism: {parallelism}
  backoffLimit: {backoff}
  template:
    metadata:
      labels:
        app.kubernetes.io/name: quintet
    spec:
      restartPolicy: OnFailure
      containers:
        - name: generate
          image: {image_yaml}
          command: [{quintet}]
          args:
{args}          env:
            # Set by the Job controller for Indexed Jobs; spelled out so that $(…) expands it.
            - name: JOB_COMPLETION_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
{resources}{mount}{volumes}"#,
        version = env!("CARGO_PKG_VERSION"),
        last = n.saturating_sub(1),
        out = options.out.display(),
        claim = options.volume_claim,
        image = options.image,
        recipe = options.recipe.display(),
        name = options.name,
        image_yaml = yaml_string(&options.image),
        quintet = yaml_string(&options.quintet),
        resources = resources(options),
    )
}

/// The finalize Job's YAML (apply after the Indexed Job completed).
pub fn finalize_yaml(options: &ManifestOptions) -> String {
    let (mount, volumes) = volume(options);
    format!(
        r#"# quintet {version}: joins the shards of job/{name} into one dataset; apply after it completed.
apiVersion: batch/v1
kind: Job
metadata:
  name: {name}-finalize
  labels:
    app.kubernetes.io/name: quintet
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: finalize
          image: {image}
          command: [{quintet}]
          args: ["finalize", {out}]
{mount}{volumes}"#,
        version = env!("CARGO_PKG_VERSION"),
        name = options.name,
        image = yaml_string(&options.image),
        quintet = yaml_string(&options.quintet),
        out = yaml_string(&options.out.to_string_lossy()),
    )
}

/// Writes `DIR/job.yaml` and `DIR/finalize-job.yaml`.
pub fn write_manifests(options: &ManifestOptions) -> Result<Manifests> {
    if options.tasks == 0 {
        bail!("--tasks must be at least 1");
    }
    let name_ok = !options.name.is_empty()
        && options.name.len() <= 54
        && options.name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-')
        && !options.name.starts_with('-')
        && !options.name.ends_with('-');
    if !name_ok {
        bail!("--name {:?} must be a DNS label: lowercase letters, digits and '-', at most 54", options.name);
    }
    if !options.out.starts_with(&options.mount_path) {
        bail!(
            "--out {} is not under --mount-path {}: the dataset must be on the shared volume",
            options.out.display(),
            options.mount_path.display()
        );
    }
    std::fs::create_dir_all(&options.dir).with_context(|| format!("cannot create {}", options.dir.display()))?;
    let manifests = Manifests { job: options.dir.join("job.yaml"), finalize: options.dir.join("finalize-job.yaml") };
    std::fs::write(&manifests.job, job_yaml(options))?;
    std::fs::write(&manifests.finalize, finalize_yaml(options))?;
    Ok(manifests)
}

/// A default Job name from a recipe path: `quintet-<stem>`.
pub fn default_name(recipe: &Path) -> String {
    let stem = recipe.file_stem().and_then(|s| s.to_str()).unwrap_or("dataset").to_ascii_lowercase();
    let stem: String = stem.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '-' }).collect();
    format!("quintet-{}", stem.trim_matches('-')).chars().take(54).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> ManifestOptions {
        ManifestOptions {
            recipe: "/data/recipes/paper.json".into(),
            out: "/data/out/paper".into(),
            dir: std::env::temp_dir(),
            tasks: 64,
            parallelism: Some(16),
            image: "registry.example/quintet:0.1".into(),
            volume_claim: "datasets".into(),
            mount_path: "/data".into(),
            name: "quintet-paper".into(),
            quintet: "/usr/local/bin/quintet".into(),
            cpu: Some("8".into()),
            memory: Some("16Gi".into()),
            jobs: 1,
            backoff_limit: None,
        }
    }

    #[test]
    fn the_job_is_indexed_over_the_shards() {
        let yaml = job_yaml(&options());
        for line in [
            "apiVersion: batch/v1",
            "kind: Job",
            "  name: quintet-paper",
            "  completionMode: Indexed",
            "  completions: 64",
            "  parallelism: 16",
            "  backoffLimit: 192",
            "      restartPolicy: OnFailure",
            "          image: \"registry.example/quintet:0.1\"",
            "          command: [\"/usr/local/bin/quintet\"]",
            "            - \"generate\"",
            "            - \"/data/recipes/paper.json\"",
            "            - \"/data/out/paper\"",
            "            - \"$(JOB_COMPLETION_INDEX)/64\"",
            "            - \"--no-finalize\"",
            "            - name: JOB_COMPLETION_INDEX",
            "                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']",
            "              cpu: \"8\"",
            "              memory: \"16Gi\"",
            "              mountPath: \"/data\"",
            "            claimName: \"datasets\"",
        ] {
            assert!(yaml.lines().any(|l| l == line), "{line:?} in\n{yaml}");
        }
        // Indentation is consistent: every non-comment line is at an even depth of spaces.
        for line in yaml.lines().filter(|l| !l.trim_start().starts_with('#') && !l.is_empty()) {
            assert_eq!((line.len() - line.trim_start().len()) % 2, 0, "{line:?}");
        }
        let finalize = finalize_yaml(&options());
        assert!(finalize.contains("  name: quintet-paper-finalize"));
        assert!(finalize.contains(r#"args: ["finalize", "/data/out/paper"]"#));
    }

    #[test]
    fn the_output_must_be_on_the_volume() {
        let mut bad = options();
        bad.out = "/elsewhere/out".into();
        assert!(write_manifests(&bad).is_err());
        bad.out = "/data/out".into();
        bad.name = "Not_A_Label".into();
        assert!(write_manifests(&bad).is_err());
        assert_eq!(default_name(Path::new("templates/tungsten-paper.json")), "quintet-tungsten-paper");
    }
}
