// The twin's truth file of a verification dataset (pipeline/verification.hpp,
// readVerificationTruth: truth.yaml's sensor model and its views' T_base_end and T_base_target
// matrices).
#include "fuzz/fuzz_support.hpp"
#include "pipeline/verification.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path dir = lscan::fuzz::scratchDirectory();
  lscan::fuzz::writeFile(dir / "truth.yaml",
                         std::string_view(reinterpret_cast<const char*>(data), size));
  try {
    (void)lscan::pipeline::readVerificationTruth(dir);
  } catch (const lscan::InputError&) {
  }
  return 0;
}
