// gesturexl prepare: extract every stream of a GENEA-layout dataset once into a feature cache
// (data/feature_cache.h documents the layout). Reruns only redo what changed.
#include <unistd.h>

#include <cstdio>
#include <string>

#include "apps/args.h"
#include "apps/commands.h"
#include "data/feature_cache.h"

namespace gxl::app {

int cmd_prepare(int argc, char** argv) {
  Args a("prepare",
         {{"--data", true, "GENEA 2023 layout root: {trn,val,tst}/{main-agent,interloctr}/{bvh,wav,tsv}"},
          {"--out", true, "cache directory (created; reruns skip up-to-date files)"},
          {"--vectors", true, "word vectors: fastText .bin/.ftz, .vec, GloVe .txt or word2vec .bin"},
          {"--fps", true, "motion frame rate (default 30)"},
          {"--target", true,
           "'paper' (default: 3 + 6J dims) or 'moving' (also every non-root position channel that moves in trn, "
           "e.g. the GENEA hip height)"}},
         argc, argv, 2);
  if (a.help() || argc <= 2) {
    std::printf("%s", a.usage("--data DIR --out CACHE --vectors MODEL",
                              "  gesturexl prepare --data testdata/genea_tiny --out cache \\\n"
                              "      --vectors testdata/wordvec/gensim/lee_fasttext_new.bin")
                          .c_str());
    return a.help() ? 0 : 2;
  }
  PrepareOptions o;
  o.data = a.str("--data");
  o.out = a.str("--out");
  o.vectors = a.str("--vectors");
  o.fps = int(a.integer("--fps", 30));
  o.target = a.str("--target", "paper");
  o.progress_tty = ::isatty(STDOUT_FILENO);
  bool open_line = false;
  PrepareReport r = prepare_cache(o, [&](const std::string& msg) {
    if (!msg.empty() && msg[0] == '\r') {
      std::printf("%s\033[K", msg.c_str());
      open_line = true;
    } else {
      std::printf("%s%s\n", open_line ? "\n" : "", msg.c_str());
      open_line = false;
    }
    std::fflush(stdout);
  });
  if (open_line) std::printf("\n");
  std::printf("prepare: %d files extracted, %d up to date, %zu sessions skipped -> %s\n", r.computed, r.kept,
              r.skipped.size(), o.out.c_str());
  return 0;
}

}  // namespace gxl::app
