// SPDX-License-Identifier: MIT
// `hil campaign list|run|export|report` (docs/campaigns.md).
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

namespace hil::app {

/// Exit codes of `hil campaign run` (the shard contract): the runs were executed, whatever their
/// verdicts; the plan or a scenario is invalid (retrying cannot help); an infrastructure error
/// (a run could not be executed or ended in ERROR: retry); stopped by a signal.
inline constexpr int kCampaignExecuted = 0;
inline constexpr int kCampaignInvalid = 2;
inline constexpr int kCampaignInfraError = 3;
inline constexpr int kCampaignInterrupted = 130;

struct CampaignOptions {
  std::filesystem::path plan;
  std::filesystem::path out;   ///< the campaign directory; default campaigns/<name>
  std::filesystem::path self;  ///< this hil executable
  int jobs = 0;                ///< 0: every core this process may run on
  std::optional<long long> index, count, chunk;
  bool json = false;
  // export
  std::string engine;  ///< "slurm", "k8s" or "parallel"
  int throttle = 0;    ///< slurm: at most this many array tasks at once (0: no limit)
  std::string image = "hil-bridge:latest";
  std::string claim = "hil-campaign";
  std::filesystem::path mount;  ///< k8s: where the shared volume is mounted (default: out's parent)
  int parallelism = 0;          ///< k8s: pods at once (0: min(chunks, 16))
  /// run: how a run's forked process runs its `hil run` arguments (main's CLI, built once in
  /// the executor and inherited); unset: hil_main.
  std::function<int(int, char**)> run_here;
};

/// The campaign directory: --out, or campaigns/<plan name>.
std::filesystem::path campaign_directory(const CampaignOptions& o, const std::string& plan_name);

int campaign_list(const CampaignOptions& o);
int campaign_run(const CampaignOptions& o);
int campaign_export(const CampaignOptions& o);
/// Exit 0 if every run has a verdict, 1 if some have none (the report says which), 3 if the
/// directory is not a campaign's or the report files cannot be written (the report is printed).
int campaign_report_command(const std::filesystem::path& dir, bool json, double fail_below,
                            bool html = false);

}  // namespace hil::app
