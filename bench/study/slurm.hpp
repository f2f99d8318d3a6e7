#pragma once
// Studies on a Slurm cluster (`m3p study PROFILE --slurm`; the user's guide is profiles/SLURM.md).
//
// A study becomes two batch jobs, both plain sbatch scripts written into the study's folder:
//   OUT/slurm/array.sbatch  a job array; task K runs `m3p study PROFILE --shard K/N` into its own
//                           database OUT/shards/K.db, with --resume, so a task that is run again
//                           (a re-submission, or `sbatch --array=K array.sbatch`) continues its shard
//   OUT/slurm/merge.sbatch  submitted with --dependency=afterok:<array job>: `m3p merge` of the N
//                           shard databases into OUT/results.db, the representative episode pictures
//                           over the whole study, and `m3p report` into OUT/report/
// Slurm does all the scheduling (array, dependency, re-runs); m3p only writes the scripts, checks a
// re-submission against what the shard databases already hold, and calls sbatch.
//
// Nothing here runs trials; every function is single-threaded.

#include <optional>
#include <string>
#include <vector>

#include "study/profile.hpp"

namespace m3p::study {

/// What the jobs of a study ask Slurm for, and the study options the tasks are given.
struct SlurmParams {
  int shards = 1;                   ///< array tasks; task K runs shard K of `shards`
  std::string partition;            ///< empty: the cluster's default partition
  std::string time_limit;           ///< per job, Slurm's [D-]HH:MM:SS; empty: the partition's default
  int cpus_per_task = 1;            ///< CPUs of each array task (and the threads of each trial, see below)
  bool threads_follow_cpus = true;  ///< tasks run `--threads $SLURM_CPUS_PER_TASK`; false: the profile's
                                    ///< thread sweep is kept (then cpus_per_task >= its largest count)
  std::optional<int> trials;        ///< `--trials N`, forwarded to every task
  bool pictures = true;             ///< the merge job stores the representative episode pictures
  bool report = true;               ///< the merge job writes the report
  bool trace = false;               ///< the array tasks run `--trace` (the profile's `trace: true` needs none)
};

/// Where a study's files are and which m3p runs it (absolute paths: the jobs run elsewhere).
struct SlurmLayout {
  std::string m3p;      ///< the m3p binary
  std::string profile;  ///< a built-in study name or the profile file
  std::string out_dir;  ///< the study's folder
  std::string name;     ///< the profile's name (job names)

  std::string ScriptDir() const { return out_dir + "/slurm"; }
  std::string LogDir() const { return out_dir + "/slurm/logs"; }
  std::string ArrayScript() const { return out_dir + "/slurm/array.sbatch"; }
  std::string MergeScript() const { return out_dir + "/slurm/merge.sbatch"; }
  std::string ShardDir() const { return out_dir + "/shards"; }
  std::string ShardDb(int k) const { return out_dir + "/shards/" + std::to_string(k) + ".db"; }
  std::string MergedDb() const { return out_dir + "/results.db"; }
  std::string ReportIndex() const { return out_dir + "/report/index.html"; }
};

/// Checks the Slurm options (InputError naming the option otherwise): shards in [1, trial_count],
/// cpus per task in [1, 1024], the time limit as [D-]HH:MM:SS and positive, the partition a
/// comma-separated list of Slurm names, and the output folder usable in #SBATCH lines.
void ValidateSlurmParams(const SlurmParams& params, const SlurmLayout& layout, int trial_count);

/// The array job's script (text of OUT/slurm/array.sbatch).
std::string SlurmArrayScript(const SlurmParams& params, const SlurmLayout& layout, int trial_count);
/// The merge job's script (text of OUT/slurm/merge.sbatch).
std::string SlurmMergeScript(const SlurmParams& params, const SlurmLayout& layout);

/// A shard's progress as its database records it.
struct ShardState {
  int index = 0;
  int trials = 0;  ///< trials of this shard
  int stored = 0;  ///< of them, stored in its database for this profile and commit
  bool has_database = false;
  bool Complete() const { return stored == trials; }
};

/// The state of every shard of `profile` (its threads as the tasks will run them) for the binary's
/// `commit`. Throws InputError when a shard database belongs to another study (another shard
/// count, profile text or commit) or is not a results database, and when OUT/shards holds more
/// shard databases than `params.shards` (a submission with more shards).
std::vector<ShardState> InspectShards(const StudyProfile& profile, const std::string& commit, const SlurmParams& params,
                                      const SlurmLayout& layout);

/// "0-3", "1,3,5-7": a sorted index list in sbatch's --array syntax.
std::string SlurmIndexList(const std::vector<int>& indices);

/// The absolute path of `program` on PATH, or empty.
std::string FindOnPath(const std::string& program);

/// A command's exit code and output.
struct CommandOutput {
  int exit_code = -1;  ///< -1: could not be run, or killed by a signal
  std::string out, err;
};
/// Runs argv[0] (looked up on PATH) with the arguments, without a shell, and waits for it.
CommandOutput RunProgram(const std::vector<std::string>& argv);

/// The job id in `sbatch --parsable` output ("123" or "123;cluster"), or empty if there is none.
std::string ParseSbatchJobId(const std::string& parsable_output);

/// `value` quoted for bash when it needs quoting.
std::string ShellQuote(const std::string& value);

}  // namespace m3p::study
