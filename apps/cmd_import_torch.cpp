// gesturexl import-torch: a PyTorch checkpoint (torch.save zip archive) as safetensors, with the original
// tensor names (nested dicts joined with "."). Every tensor is written as F32 (integer buffers such as
// num_batches_tracked included); the original non-F32 dtypes and the int/float scalars go to the metadata
// ("gesturexl.torch_dtypes", "gesturexl.torch_scalars"). --prefix P keeps only the names that start with P and
// strips it, e.g. --prefix gen_dict. for the GENEA FGD extractor, or --prefix model. for a Lightning file.
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "apps/args.h"
#include "apps/commands.h"
#include "core/error.h"
#include "core/safetensors.h"
#include "core/torch_checkpoint.h"
#include "data/bvh.h"

namespace gxl::app {

int cmd_import_torch(int argc, char** argv) {
  Args a("import-torch", {{"--prefix", true, "keep only tensors whose name starts with P, without P"}}, argc, argv, 2);
  if (a.help() || argc <= 2) {
    std::printf("%s", a.usage("IN.pt OUT.safetensors [--prefix P]",
                              "  gesturexl import-torch model_checkpoint_30.bin fgd.safetensors --prefix gen_dict.\n"
                              "  gesturexl import-torch state_dict.pt model.safetensors\n")
                          .c_str());
    return a.help() ? 0 : 2;
  }
  GXL_CHECK(a.positional().size() == 2, "import-torch: expected IN.pt OUT.safetensors, got ", a.positional().size(),
            " arguments (see gesturexl import-torch --help)");
  const std::string in = a.positional()[0], out = a.positional()[1], prefix = a.str("--prefix", "");
  check_not_same_file(out, in);
  const TorchCheckpoint ck = TorchCheckpoint::open(in);
  std::vector<std::vector<float>> data;
  std::vector<SafetensorsTensorRef> refs;
  nlohmann::json dtypes = nlohmann::json::object(), scalars = nlohmann::json::object();
  data.reserve(ck.names().size());
  for (const std::string& name : ck.names()) {
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string key = name.substr(prefix.size());
    GXL_CHECK(!key.empty(), "import-torch: ", in, ": tensor '", name, "' has no name left after --prefix ", prefix);
    const TorchTensorInfo& t = ck.tensor(name);
    data.push_back(ck.read_f32(name));
    refs.push_back({key, t.shape, data.back().data()});
    if (t.dtype != "F32") dtypes[key] = t.dtype;
  }
  GXL_CHECK(!refs.empty(), "import-torch: ", in, ": no tensor", prefix.empty() ? "" : " under prefix '" + prefix + "'",
            " (", ck.names().size(), " tensors in the file)");
  for (auto& [name, v] : ck.scalars())
    if (name.rfind(prefix, 0) == 0 || prefix.empty()) scalars[name] = v;
  write_safetensors(out, refs,
                    {{"gesturexl.torch_source", in},
                     {"gesturexl.torch_dtypes", dtypes.dump()},
                     {"gesturexl.torch_scalars", scalars.dump()}});
  std::printf("import-torch: %zu tensors from %s -> %s\n", refs.size(), in.c_str(), out.c_str());
  return 0;
}

}  // namespace gxl::app
