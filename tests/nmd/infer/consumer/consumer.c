/* Loads a model through the installed C library; exit 0 if it loads. */
#include <stdio.h>

#include "nmd_c.h"

int main(int argc, char** argv) {
  nmd_model* model = NULL;
  nmd_model_info info;
  if (argc != 2 || nmd_model_create_from_file(argv[1], &model) != NMD_OK ||
      nmd_model_get_info(model, &info) != NMD_OK) {
    fprintf(stderr, "consumer_c: %s\n", nmd_last_error());
    return 1;
  }
  printf("consumer_c: %d joints\n", info.joints);
  nmd_model_destroy(model);
  return 0;
}
