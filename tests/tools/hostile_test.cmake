# The nmd program against inputs and outputs that must be refused, from outside:
# each case runs a command and checks its exit code and the start of its
# message. -DNMD=<nmd binary> -DREPO=<checkout> -DDATA=<data folder> -DWORK=<scratch>
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
set(model ${REPO}/docs/models/nmd-bandai2.safetensors)
set(clip ${DATA}/xia-test/angry_01_000.bvh)
function(expect code needle)
  execute_process(COMMAND ${NMD} ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                  TIMEOUT 60)
  if(NOT rc EQUAL code)
    message(FATAL_ERROR "nmd ${ARGN}: exit ${rc}, expected ${code}\n${out}${err}")
  endif()
  string(FIND "${out}${err}" "${needle}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "nmd ${ARGN}: the message lacks '${needle}'\n${out}${err}")
  endif()
endfunction()

# A folder, a FIFO and a device given as the model: refused, no hang, no abort.
expect(1 "is a directory" transfer --model ${WORK} --content ${clip} --style ${clip} --out ${WORK}/o.bvh)
execute_process(COMMAND mkfifo ${WORK}/fifo)
expect(1 "not a regular file" transfer --model ${WORK}/fifo --content ${clip} --style ${clip} --out ${WORK}/o.bvh)
expect(1 "not a regular file" encode --model /dev/zero ${clip})
expect(1 "is a directory" convert ${WORK} ${WORK}/o.bvh)
expect(1 "not a regular file" convert ${WORK}/fifo ${WORK}/o.bvh)

# Outputs: never over something that is not a regular file, never over an input.
expect(1 "not a regular file" convert ${clip} ${WORK}/fifo)
if(NOT EXISTS ${WORK}/fifo OR IS_DIRECTORY ${WORK}/fifo)
  message(FATAL_ERROR "the FIFO was replaced")
endif()
expect(2 "is one of the inputs" transfer --model ${model} --content ${clip} --style ${clip} --out ${clip})
expect(2 "OUT is IN" export ${model} ${model})
# The lock's options take their words only.
expect(2 "--foot-lock-root must be" transfer --model ${model} --content ${clip} --style ${clip} --out ${WORK}/o.bvh --foot-lock-root up)
expect(2 "--side-lean must be" transfer --model ${model} --content ${clip} --style ${clip} --out ${WORK}/o.bvh --side-lean left)
expect(2 "--foot-lock-stream must be" transfer --model ${model} --content ${clip} --style ${clip} --out ${WORK}/o.bvh --foot-lock-stream -2)
expect(2 "excludes --foot-lock-anchor" transfer --model ${model} --content ${clip} --style ${clip} --out ${WORK}/o.bvh --foot-lock-stream 15 --foot-lock-anchor mean)
expect(2 "swap_fixed_encoders" train --out ${WORK}/t.ckpt.safetensors --swap-fixed-encoders)
expect(2 "style_adv_steps" train --out ${WORK}/t.ckpt.safetensors --w-style-adv 1 --style-adv-steps 0)
file(WRITE ${WORK}/pairs.csv "content,style,out\n${clip},${clip},../escape.bvh\n")
expect(1 "inside the output folder" transfer --model ${model} --pairs ${WORK}/pairs.csv --out-dir ${WORK}/out)
if(EXISTS ${WORK}/escape.bvh)
  message(FATAL_ERROR "an output escaped --out-dir")
endif()
