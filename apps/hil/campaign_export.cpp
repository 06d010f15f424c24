// SPDX-License-Identifier: MIT
// `hil campaign export`: the submit file of a Slurm array, a Kubernetes Indexed Job or a GNU
// parallel command line for a plan (docs/campaigns.md "Shards").
#include <algorithm>
#include <cctype>
#include <iostream>

#include <fmt/format.h>

#include "apps/hil/campaign.hpp"
#include "apps/hil/campaign_plan.hpp"
#include "apps/hil/run_dir.hpp"

namespace hil::app {

namespace fs = std::filesystem;

namespace {

/// A path for an #SBATCH --output pattern: % is Slurm's, %% a literal one.
std::string slurm_escape(const std::string& s) {
  std::string out;
  for (const char c : s) out += c == '%' ? std::string("%%") : std::string(1, c);
  return out;
}

/// A Kubernetes object name: lower-case letters, digits and '-', at most 52 characters (a Job's
/// pods add a suffix).
std::string k8s_name(const std::string& s) {
  std::string out = "hil-";
  for (const char c : s) {
    const char l = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    out += std::isalnum(static_cast<unsigned char>(l)) ? l : '-';
  }
  out = out.substr(0, 52);
  while (!out.empty() && out.back() == '-') out.pop_back();
  return out;
}

std::string yaml_quote(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) out += c == '"' || c == '\\' ? std::string("\\") + c : std::string(1, c);
  return out + "\"";
}

}  // namespace

int campaign_export(const CampaignOptions& o) {
  const Plan plan = load_plan(o.plan);
  (void)check_plan_inputs(plan, o.self.parent_path());  // what every task would refuse
  const fs::path dir = fs::absolute(campaign_directory(o, plan.name)).lexically_normal();
  const std::size_t total = plan.size();
  // Default chunk: at most 100 array tasks / pods (each start costs a scheduler about a second).
  if (o.chunk && *o.chunk < 1) throw std::invalid_argument("--chunk: at least 1 run per chunk");
  const std::size_t k = o.chunk ? static_cast<std::size_t>(*o.chunk) : (total + 99) / 100;
  const std::size_t chunks = (total + k - 1) / k;
  if (o.engine == "slurm") {
    // #SBATCH lines are not a shell: a path with white space or quotes cannot be written there,
    // and Slurm expands % in --output (%% is a literal %).
    for (const std::string& p : {dir.string()})
      if (p.find_first_of(" \t\n\"'\\") != std::string::npos)
        throw std::invalid_argument(fmt::format(
            "--slurm: \"{}\" holds white space, a quote or a backslash, which an #SBATCH line "
            "cannot carry: use a path without them",
            p));
  }
  fs::create_directories(dir / "logs");
  const std::vector<std::string> run{o.self.string(), "campaign",   "run",     plan.file.string(),
                                     "--out",         dir.string(), "--chunk", std::to_string(k)};
  const int per_task = std::max(1, o.jobs);
  fs::path file;
  std::string text;
  if (o.engine == "slurm") {
    file = dir / "campaign.sbatch";
    text = fmt::format(
        "#!/bin/bash\n"
        "# hil campaign {name}: {total} runs in {chunks} array tasks of {k} (written by hil "
        "campaign export).\n"
        "# Submit: sbatch {file}\n"
        "# The plan, its scenarios, the controllers, hil and {dir} must be at these paths on "
        "every\n"
        "# node (a shared filesystem). Each task runs chunk $SLURM_ARRAY_TASK_ID; runs already\n"
        "# complete are skipped, so submitting again (or `sbatch --array=<failed ids>`) retries\n"
        "# exactly what is missing. Task exit codes: 0 runs executed, 2 invalid plan (do not\n"
        "# retry), 3 infrastructure error (retry), 130 stopped.\n"
        "#SBATCH --job-name={job}\n"
        "#SBATCH --array=0-{last}{throttle}\n"
        "#SBATCH --ntasks=1\n"
        "#SBATCH --cpus-per-task={cpus}\n"
        "#SBATCH --output={logdir}/logs/%A_%a.out\n"
        "#SBATCH --error={logdir}/logs/%A_%a.out\n"
        "exec {cmd} --index \"$SLURM_ARRAY_TASK_ID\" --jobs {cpus}\n",
        fmt::arg("name", plan.name), fmt::arg("total", total), fmt::arg("chunks", chunks),
        fmt::arg("k", k), fmt::arg("file", (dir / "campaign.sbatch").string()),
        fmt::arg("dir", dir.string()), fmt::arg("logdir", slurm_escape(dir.string())),
        fmt::arg("job", "hil-" + plan.name), fmt::arg("last", chunks - 1),
        fmt::arg("throttle", o.throttle > 0 ? fmt::format("%{}", o.throttle) : ""),
        fmt::arg("cpus", per_task), fmt::arg("cmd", shell_join(run)));
  } else if (o.engine == "k8s") {
    file = dir / "campaign-job.yaml";
    const fs::path mount = o.mount.empty() ? dir.parent_path() : o.mount;
    std::string command;
    std::vector<std::string> argv = run;
    argv[0] = "hil";  // the image's
    argv.emplace_back("--index");
    argv.emplace_back("$(JOB_COMPLETION_INDEX)");  // Kubernetes expands it from the env below
    argv.emplace_back("--jobs");
    argv.push_back(std::to_string(per_task));
    for (const auto& a : argv) command += "            - " + yaml_quote(a) + "\n";
    const std::size_t parallel = o.parallelism > 0 ? static_cast<std::size_t>(o.parallelism)
                                                   : std::min<std::size_t>(chunks, 16);
    text = fmt::format(
        "# hil campaign {name}: {total} runs in {chunks} indexed completions of {k} (written by "
        "hil campaign export).\n"
        "# Apply: kubectl apply -f {file}\n"
        "# The volume (claim {claim}) is mounted at {mount} and must hold the plan, its scenarios "
        "and\n# {dir} at these paths; the image must have hil and the controllers on PATH.\n"
        "# Exit 2 (invalid plan or scenario) fails the index at once; any other failure is "
        "retried\n# up to backoffLimitPerIndex times. Runs already complete are skipped on a "
        "retry.\n"
        "apiVersion: batch/v1\n"
        "kind: Job\n"
        "metadata:\n"
        "  name: {job}\n"
        "spec:\n"
        "  completionMode: Indexed\n"
        "  completions: {chunks}\n"
        "  parallelism: {parallel}\n"
        "  backoffLimitPerIndex: 3\n"
        "  podFailurePolicy:\n"
        "    rules:\n"
        "      - action: FailIndex\n"
        "        onExitCodes:\n"
        "          containerName: hil\n"
        "          operator: In\n"
        "          values: [2]\n"
        "      - action: Ignore\n"
        "        onPodConditions:\n"
        "          - type: DisruptionTarget\n"
        "  template:\n"
        "    spec:\n"
        "      restartPolicy: Never\n"
        "      containers:\n"
        "        - name: hil\n"
        "          image: {image}\n"
        "          command:\n{command}"
        "          env:\n"
        "            - name: JOB_COMPLETION_INDEX\n"
        "              valueFrom:\n"
        "                fieldRef:\n"
        "                  fieldPath: "
        "metadata.annotations['batch.kubernetes.io/job-completion-index']\n"
        "          resources:\n"
        "            requests:\n"
        "              cpu: \"{cpus}\"\n"
        "          volumeMounts:\n"
        "            - name: campaign\n"
        "              mountPath: {mountq}\n"
        "      volumes:\n"
        "        - name: campaign\n"
        "          persistentVolumeClaim:\n"
        "            claimName: {claim}\n",
        fmt::arg("name", plan.name), fmt::arg("total", total), fmt::arg("chunks", chunks),
        fmt::arg("k", k), fmt::arg("file", (dir / "campaign-job.yaml").string()),
        fmt::arg("claim", o.claim), fmt::arg("mount", mount.string()),
        fmt::arg("mountq", yaml_quote(mount.string())), fmt::arg("dir", dir.string()),
        fmt::arg("job", k8s_name(plan.name)), fmt::arg("parallel", parallel),
        fmt::arg("image", yaml_quote(o.image)), fmt::arg("command", command),
        fmt::arg("cpus", per_task));
  } else {
    file = dir / "campaign-parallel.sh";
    text = fmt::format(
        "#!/bin/sh\n"
        "# hil campaign {name}: {total} runs in {chunks} GNU parallel jobs of {k} (written by hil "
        "campaign export).\n"
        "# Each job runs the chunk its input line names (-q: the words reach hil as written). Add\n"
        "# --sshloginfile FILE to spread the jobs over hosts that see {dir}, the plan and its\n"
        "# scenarios at these paths. Running this again skips the jobs the joblog records as "
        "done\n# (--resume); use --resume-failed to retry failed ones.\n"
        "seq 0 {last} | parallel -q --jobs {jobs} --joblog {joblog} --resume {cmd} --index {{}} "
        "--jobs 1\n",
        fmt::arg("last", chunks - 1), fmt::arg("name", plan.name), fmt::arg("total", total),
        fmt::arg("chunks", chunks), fmt::arg("k", k), fmt::arg("dir", dir.string()),
        fmt::arg("jobs", o.parallelism > 0 ? std::to_string(o.parallelism) : std::string("100%")),
        fmt::arg("joblog", shell_join({(dir / "parallel.joblog").string()})),
        fmt::arg("cmd", shell_join(run)));
  }
  write_atomically(file, text);
  fs::permissions(file, fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                  fs::perm_options::add);
  std::cerr << fmt::format("hil campaign: {} runs in {} chunks of {}: wrote\n", total, chunks, k);
  std::cout << file.string() << "\n";
  return 0;
}

}  // namespace hil::app
