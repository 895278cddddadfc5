!> memory: the engine's memory per particle of an SPH scene (memory_sph_bytes_per_particle,
!! the estimate --check prints), the memory this machine has available (Linux
!! /proc/meminfo MemAvailable) for the refusal of a run that cannot fit; and the C
!! library's handling of large blocks (memory_release_large_blocks), so that the
!! transient per-particle arrays (hydro's factors, the tree walks' lists, permutation
!! scratch) go back to the system when released instead of staying resident
!! (docs/decisions/memory.md).
module memory
   use iso_c_binding, only: c_int, c_long
   use kinds, only: dp
   use particle_fields, only: table_bytes
   implicit none
   private
   public :: available_memory_bytes, memory_release_large_blocks, memory_sph_bytes_per_particle

   !> bytes per particle beyond the stored fields of the table: the tree's nodes (tree.f90
   !! tree_memory_bytes: 132 B per node, 0.16 nodes per particle at N = 1e5 with leaves of
   !! 12 particles: 21 B) and the largest transient, hydro's four factors per particle in
   !! single precision (hydro.f90 hydro_forces, 16 B), which is live with every stored
   !! field at once. benchmarks/engine_memory.py measures the sum (docs/results/memory.md).
   integer, parameter :: tree_bytes_per_particle = 21
   integer, parameter :: scratch_bytes_per_particle = 16

   !> blocks of at least this many bytes are mapped and unmapped one by one (glibc's
   !! initial M_MMAP_THRESHOLD, held fixed)
   integer(c_long), parameter :: large_block_bytes = 128*1024

   interface
      function c_fix_mmap_threshold(bytes) bind(c, name='tdek_fix_mmap_threshold') result(done)
         import :: c_int, c_long
         integer(c_long), value :: bytes
         integer(c_int) :: done
      end function c_fix_mmap_threshold
   end interface

contains

   !> the estimate of the engine's peak memory per particle in an SPH scene with these
   !! features (particle_fields.f90 need_*: steps split around the hole's flow, relativistic)
   pure integer function memory_sph_bytes_per_particle(split_steps, relativistic)
      logical, intent(in) :: split_steps, relativistic
      memory_sph_bytes_per_particle = table_bytes(.true., split_steps, relativistic) + tree_bytes_per_particle + &
                                      scratch_bytes_per_particle
   end function memory_sph_bytes_per_particle

   !> large blocks (large_block_bytes and up) are returned to the system when released;
   !! called once by the engine at start (where the C library is not glibc, its own rule
   !! stays)
   subroutine memory_release_large_blocks()
      integer(c_int) :: done
      done = c_fix_mmap_threshold(large_block_bytes)
   end subroutine memory_release_large_blocks

   !> MemAvailable in bytes, or a negative value when it cannot be read (not Linux)
   function available_memory_bytes() result(bytes)
      real(dp) :: bytes
      character(len=256) :: line
      integer :: unit, ios
      real(dp) :: kib
      bytes = -1.0_dp
      open (newunit=unit, file='/proc/meminfo', status='old', action='read', iostat=ios)
      if (ios /= 0) return
      do
         read (unit, '(a)', iostat=ios) line
         if (ios /= 0) exit
         if (index(line, 'MemAvailable:') == 1) then
            read (line(len('MemAvailable:') + 1:), *, iostat=ios) kib
            if (ios == 0) bytes = kib*1024.0_dp
            exit
         end if
      end do
      close (unit)
   end function available_memory_bytes

end module memory
