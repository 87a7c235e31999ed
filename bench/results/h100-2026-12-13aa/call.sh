set -x
tar -xJf .carry/gpu-fu.tar.xz && tar -xJf .carry/gpu-a.tar.xz
export LD_LIBRARY_PATH=$PWD/build-gpu/lib
ldd build-gpu/bin/drift | grep 'not found'
for b in build-gpu build-a; do s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' $b/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }; done
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader
mkdir -p /tmp/o
save() { tar -czf $OUT/all.tgz -C /tmp/o .; }
SAME=1 ROUNDS=2 NPS=4 PER="4194304 25000000" DTS="0.0025 1e-9" SMS="25" bash bench/ab_crossing.sh build-a build-gpu /tmp/o/ab 2>&1 | tee /tmp/o/ab.log; save
KERNELS=1 ROUNDS=0 PER="4194304 25000000" DTS="0.0025 1e-9" bash bench/ab_crossing.sh build-a build-gpu /tmp/o/k 2>&1 | tail -5; save
# second call
tar -xJf .carry/gpu-fu.tar.xz
export LD_LIBRARY_PATH=$PWD/build-gpu/lib
mkdir -p /tmp/o
timeout 560 bash bench/gpu_run.sh build-gpu /tmp/o/t tests 2>&1 | tail -30
cp /tmp/o/t/* $OUT/ 2>/dev/null; ls $OUT
