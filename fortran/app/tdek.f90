!> tdek: the engine. `tdek FILE.nml` runs the scene the namelist describes;
!! `tdek --check FILE.nml` validates and prints the resolved parameters.
!! Exit status: 0 success, 2 invalid input (one line on stderr naming group.key),
!! 3 a run that failed numerically (state saved), 128 + signal after SIGTERM/SIGINT
!! (checkpoint written), 1 other errors (I/O).
program tdek_main
   use, intrinsic :: iso_fortran_env, only: error_unit, output_unit
   use params, only: params_t, params_read, params_write, params_write_doc, params_write_json, msg_len, path_len
   use run_directory, only: has_entries, clear_run_outputs, lock_run_directory
   use particles, only: particles_t
   use file_utils, only: make_directory, exit_now
   use run_loop, only: scene_t, run_scene, run_failed
   use scene_geodesic, only: geodesic_scene_t
   use scene_sph, only: sph_scene_t
   use signals, only: signals_install
   use memory, only: memory_release_large_blocks
   use version, only: code_version, code_source
   implicit none

   integer, parameter :: max_overrides = 64
   character(len=*), parameter :: usage = 'usage: tdek [--check] FILE.nml [--set group.key=value ...] | tdek --doc | '// &
                                          'tdek --options-json'
   type(params_t), target :: p
   type(particles_t) :: parts
   class(scene_t), allocatable :: scene
   character(len=path_len) :: arg, nml_path
   character(len=path_len) :: overrides(max_overrides)
   character(len=msg_len) :: msg
   logical :: check_only, locked
   integer :: ierr, k, n_overrides

   check_only = .false.
   nml_path = ''
   n_overrides = 0
   k = 1
   do while (k <= command_argument_count())
      call get_command_argument(k, arg)
      select case (trim(arg))
      case ('--help', '-h')
         write (output_unit, '(a)') usage
         call quit(0)
      case ('--version')
         write (output_unit, '(a)') 'tdek '//code_version//' ('//code_source//')'
         call quit(0)
      case ('--doc')
         call params_write_doc(output_unit)
         call quit(0)
      case ('--options-json')
         call params_write_json(output_unit)
         call quit(0)
      case ('--check')
         check_only = .true.
      case ('--set')
         k = k + 1
         if (n_overrides == max_overrides) call fail(2, '--set: too many overrides')
         n_overrides = n_overrides + 1
         call get_command_argument(k, overrides(n_overrides))
      case default
         if (len_trim(nml_path) > 0) call fail(2, 'unexpected argument '''//trim(arg)//'''; '//usage)
         nml_path = arg
      end select
      k = k + 1
   end do
   if (len_trim(nml_path) == 0) call fail(2, 'no namelist file given; '//usage)

   call params_read(nml_path, p, ierr, msg, overrides(1:n_overrides))
   if (ierr /= 0) call fail(2, msg)
   if (check_only) then
      call params_write(output_unit, p)
      if (has_entries(p%run%output_dir) .and. .not. (p%run%restart .or. p%run%overwrite)) &
         write (output_unit, '(a)') '  (note: run.output_dir exists and is not empty; a run will refuse '// &
         'unless run.restart or run.overwrite is set)'
      call quit(0)
   end if

   ! a run in progress holds the directory's lock; a finished or killed one does not
   call lock_run_directory(p%run%output_dir, .false., locked, ierr, msg)
   if (ierr /= 0) call fail(ierr, msg)
   if (has_entries(p%run%output_dir)) then
      if (.not. (p%run%restart .or. p%run%overwrite)) call fail(2, 'run.output_dir = '''//trim(p%run%output_dir)// &
         ''': exists and is not empty; continue it with --set run.restart=.true. (and a later run.t_end) '// &
         'or replace it with --set run.overwrite=.true.')
   else if (p%run%restart) then
      call fail(2, 'run.restart = .true.: run.output_dir = '''//trim(p%run%output_dir)//''' holds no run to continue')
   end if

   call signals_install()
   call memory_release_large_blocks()
   select case (trim(p%run%scene))
   case ('geodesic')
      allocate (geodesic_scene_t :: scene)
   case default
      allocate (sph_scene_t :: scene)
   end select
   call scene%prepare(p, parts, ierr, msg)
   if (ierr /= 0) call fail(2, msg)
   call start_output_dir()
   call run_scene(p, parts, scene, ierr, msg)
   if (ierr == run_failed) call fail(run_failed, msg)
   if (ierr == 2) call fail(2, msg)
   if (ierr > 128) call stopped(ierr, msg)
   if (ierr /= 0) call fail(1, msg)
   call quit(0)

contains

   subroutine start_output_dir()
      integer :: status
      call make_directory(p%run%output_dir, status)
      if (status /= 0) call fail(1, 'cannot create run.output_dir = '''//trim(p%run%output_dir)//'''')
      if (.not. locked) then
         call lock_run_directory(p%run%output_dir, .true., locked, status, msg)
         if (status /= 0) call fail(status, msg)
      end if
      if (p%run%overwrite .and. .not. p%run%restart) then
         call clear_run_outputs(p%run%output_dir, status)
         if (status /= 0) call fail(1, 'run.overwrite: cannot remove the earlier outputs in '''// &
                                    trim(p%run%output_dir)//'''')
      end if
   end subroutine start_output_dir

   subroutine fail(code, text)
      integer, intent(in) :: code
      character(len=*), intent(in) :: text
      write (error_unit, '(a)') 'tdek: error: '//trim(text)
      if (code == 1) then
         ! an I/O failure: the HDF5 library's exit handler may crash on the file it could
         ! not close; what tdek keeps is complete (the failed file was removed)
         flush (output_unit)
         flush (error_unit)
         call exit_now(code)
      end if
      call quit(code)
   end subroutine fail

   !> a stop on request (a signal): not an error
   subroutine stopped(code, text)
      integer, intent(in) :: code
      character(len=*), intent(in) :: text
      write (error_unit, '(a)') 'tdek: stopped: '//trim(text)
      call quit(code)
   end subroutine stopped

   subroutine quit(code)
      integer, intent(in) :: code
      flush (output_unit)
      stop code, quiet=.true.
   end subroutine quit

end program tdek_main
