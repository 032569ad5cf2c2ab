// libFuzzer target: the TOML robot/weights config (nfoc --config FILE), then what the command
// line does with a config that loads: the LOC and NFOC designs at the upright state.
// Contract: ParseTwrConfig returns a validated config or throws nfoc::InputError; nothing else
// escapes, and a design that reports success has finite gains.
#include <cstddef>
#include <cstdint>
#include <string>

#include "check.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/config.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  static const nfoc::TwrConfig base{};
  nfoc::TwrConfig cfg;
  try {
    cfg = nfoc::ParseTwrConfig(text, "fuzz.toml", base);
  } catch (const nfoc::InputError&) {
    return 0;
  }
  // A loaded config must resolve (ParseTwrConfig validated it): an InputError here is a bug,
  // so it is not caught.
  const nfoc::TwrModel model(cfg.robot.Resolve());
  for (const auto kind : {nfoc::ControllerKind::kLoc, nfoc::ControllerKind::kNfoc}) {
    const nfoc::ControllerDesign d = nfoc::DesignTwrController(kind, model, cfg.weights);
    if (d.summary.IsUsable() != (d.controller != nullptr))
      nfoc::fuzz::Fail("design usable without a controller, or the reverse", d.summary);
    if (d.controller)
      nfoc::fuzz::CheckUsableGain(d.summary, d.controller->gain(),
                                  nfoc::CareOptions{}.residual_tolerance);
  }
  return 0;
}
