# What the process asks of LibTorch: threads, device, the version it was built
# against, tensor values as plain numbers, tensors in the safetensors layout.
# The first module that links torch.
funphase_add_module(runtime
  SOURCES runtime.cpp safetensors.cpp
  DEPENDS funphase_core)
