#pragma once
// The host's side of the job file (common/job/job_view.hpp has the layout and the firmware's
// noexcept reader): the encoder, the throwing decoder that builds an owning Job, and the
// file helpers. Host only: these allocate and throw.

#include "common/job/job.hpp"
#include "common/job/job_view.hpp"

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

namespace coweld {

/// Host: the file bytes of `job`. Throws std::runtime_error when the job cannot be written
/// (a text too long, counts above the limits, a sample without one entry per robot) or when
/// the result would not pass JobView::open (the message is the decoder's).
std::vector<std::uint8_t> encode_job(const Job& job);

/// As encode_job, but without the value checks: writes NaNs, bad quaternions, bad indices and
/// enum values as they are. For tests and fuzz seeds; still throws on what it cannot write.
std::vector<std::uint8_t> encode_job_unchecked(const Job& job);

/// Host: validates and decodes a job file. Throws std::runtime_error with the decoder's message.
Job decode_job(std::span<const std::uint8_t> bytes);

/// Host: a job view as an owning Job.
Job to_job(const JobView& view);

/// Host file helpers; errors name the path.
void write_job_file(const std::filesystem::path& path, const Job& job);
Job read_job_file(const std::filesystem::path& path);

}  // namespace coweld
